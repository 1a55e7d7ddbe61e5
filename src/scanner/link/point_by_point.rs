//! A plain GeoCOM instrument, without the streaming extension: the link
//! turns it to each direction of a grid and measures, one point at a time.

use std::sync::Arc;
use std::sync::atomic::Ordering;

use super::conn::Conn;
use super::{Drop, Grid, LinkError, Session};
use crate::cloud::{Batch, Point, Pose, Setup};
use crate::scanner::polar::Station;
use crate::scanner::{geocom, rpc};

impl Session {
    /// A plain GeoCOM instrument: turn to each direction of the grid
    /// (AUT_MakePositioning), measure (BAP_MeasDistanceAngle), one column
    /// per batch. Slow, but how total stations are driven. Resumes at the
    /// next cell after a reconnect, and after a stop at the next direction.
    pub(super) async fn point_by_point(&mut self, conn: &mut Conn, grid: Grid) -> Result<(), Drop> {
        if !is_valid(&grid) {
            return Err(Drop::Fatal(LinkError::InvalidGrid));
        }
        let station = self.station(conn).await?;
        let setup = Arc::new(Setup::new(
            0,
            Pose::from_heading(0.0, [station.e0, station.n0, station.h0 + station.hi]),
        ));
        let cells = grid.cells();
        // Progress counts directions: a column of a slow instrument takes
        // long enough that the crew wants to see it move.
        self.counters
            .setup_frames
            .store(cells as u64, Ordering::Relaxed);
        let mut column = Vec::new();
        // `next_cell` moves only when a column is delivered, so a column
        // cut by a disconnect is measured again whole.
        let mut k = self.next_cell;
        while k < cells {
            // Held between two directions; going on where it stopped.
            self.hold(conn).await?;
            column.extend(self.measure(conn, grid.cell(k), &station).await?);
            k += 1;
            self.counters
                .setup_frames_done
                .store(k as u64, Ordering::Relaxed);
            if k.is_multiple_of(grid.rows()) || k == cells {
                self.deliver(&setup, std::mem::take(&mut column)).await?;
                self.next_cell = k;
            }
        }
        self.finished_setups = 1;
        self.counters.setups_done.store(1, Ordering::Relaxed);
        Ok(())
    }

    /// Where the instrument stands (TMC_GetStation), unoriented.
    async fn station(&mut self, conn: &mut Conn) -> Result<Station, Drop> {
        let st = match self.request(conn, rpc::TMC_GET_STATION, vec![]).await? {
            Ok(v) => v,
            Err(rc) => return Err(Drop::Io(format!("station refused ({rc})"))),
        };
        let (Some(e0), Some(n0), Some(h0), Some(hi)) = (
            number(&st, 0),
            number(&st, 1),
            number(&st, 2),
            number(&st, 3),
        ) else {
            return Err(Drop::Io("malformed station".into()));
        };
        Ok(Station {
            e0,
            n0,
            h0,
            hi,
            orientation: 0.0,
        })
    }

    /// The instrument turned to `(hz, v)` and its measurement there: none
    /// where no target answered (TMC_DIST_ERROR is a missing return, not a
    /// failure).
    async fn measure(
        &mut self,
        conn: &mut Conn,
        (hz, v): (f64, f64),
        station: &Station,
    ) -> Result<Option<Point>, Drop> {
        let turn = vec![
            geocom::double(hz, 9),
            geocom::double(v, 9),
            "0".into(),
            "0".into(),
            "0".into(),
        ];
        if let Err(rc) = self.request(conn, rpc::AUT_MAKE_POSITIONING, turn).await? {
            return Err(Drop::Io(format!("positioning refused ({rc})")));
        }
        let Ok(m) = self
            .request(conn, rpc::BAP_MEAS_DISTANCE_ANGLE, vec!["1".into()])
            .await?
        else {
            return Ok(None);
        };
        let (Some(mhz), Some(mv), Some(d)) = (number(&m, 0), number(&m, 1), number(&m, 2)) else {
            return Ok(None);
        };
        let [x, y, z] = station.project(mhz, mv, d);
        Ok(Some(Point {
            x,
            y,
            z,
            intensity: None,
            rgb: None,
        }))
    }

    /// A measured column, as one batch to the daemon.
    async fn deliver(&mut self, setup: &Arc<Setup>, points: Vec<Point>) -> Result<(), Drop> {
        self.counters.frames.fetch_add(1, Ordering::Relaxed);
        self.counters
            .points
            .fetch_add(points.len() as u64, Ordering::Relaxed);
        let batch = Batch {
            setup: setup.clone(),
            points,
        };
        self.tx
            .send(batch)
            .await
            .map_err(|_| Drop::Fatal(LinkError::Closed))
    }
}

/// A grid the instrument can be turned over: finite, with positive steps
/// and ranges that do not run backwards.
fn is_valid(grid: &Grid) -> bool {
    let finite = [grid.hz[0], grid.hz[1], grid.v[0], grid.v[1]]
        .iter()
        .all(|v| v.is_finite());
    finite
        && grid.hz_step > 0.0
        && grid.v_step > 0.0
        && grid.hz[1] >= grid.hz[0]
        && grid.v[1] >= grid.v[0]
}

/// Field `i` of a reply as a number.
fn number(v: &[String], i: usize) -> Option<f64> {
    v.get(i).and_then(|x| x.parse::<f64>().ok())
}
