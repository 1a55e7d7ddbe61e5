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
        let finite = [grid.hz[0], grid.hz[1], grid.v[0], grid.v[1]]
            .iter()
            .all(|v| v.is_finite());
        if !(finite
            && grid.hz_step > 0.0
            && grid.v_step > 0.0
            && grid.hz[1] >= grid.hz[0]
            && grid.v[1] >= grid.v[0])
        {
            return Err(Drop::Fatal(LinkError::InvalidGrid));
        }
        let f = |v: &[String], i: usize| v.get(i).and_then(|x| x.parse::<f64>().ok());
        let st = match self.request(conn, rpc::TMC_GET_STATION, vec![]).await? {
            Ok(v) => v,
            Err(rc) => return Err(Drop::Io(format!("station refused ({rc})"))),
        };
        let (Some(e0), Some(n0), Some(h0), Some(hi)) = (f(&st, 0), f(&st, 1), f(&st, 2), f(&st, 3))
        else {
            return Err(Drop::Io("malformed station".into()));
        };
        let station = Station {
            e0,
            n0,
            h0,
            hi,
            orientation: 0.0,
        };
        let setup = Arc::new(Setup::new(0, Pose::from_heading(0.0, [e0, n0, h0 + hi])));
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
            let (hz, v) = grid.cell(k);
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
            // No target (TMC_DIST_ERROR) is a missing return, not a failure.
            if let Ok(m) = self
                .request(conn, rpc::BAP_MEAS_DISTANCE_ANGLE, vec!["1".into()])
                .await?
                && let (Some(mhz), Some(mv), Some(d)) = (f(&m, 0), f(&m, 1), f(&m, 2))
            {
                let [x, y, z] = station.project(mhz, mv, d);
                column.push(Point {
                    x,
                    y,
                    z,
                    intensity: None,
                    rgb: None,
                });
            }
            k += 1;
            self.counters
                .setup_frames_done
                .store(k as u64, Ordering::Relaxed);
            if k.is_multiple_of(grid.rows()) || k == cells {
                self.counters.frames.fetch_add(1, Ordering::Relaxed);
                self.counters
                    .points
                    .fetch_add(column.len() as u64, Ordering::Relaxed);
                let batch = Batch {
                    setup: setup.clone(),
                    points: std::mem::take(&mut column),
                };
                self.tx
                    .send(batch)
                    .await
                    .map_err(|_| Drop::Fatal(LinkError::Closed))?;
                self.next_cell = k;
            }
        }
        self.finished_setups = 1;
        self.counters.setups_done.store(1, Ordering::Relaxed);
        Ok(())
    }
}
