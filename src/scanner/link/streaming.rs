//! A scanner with the streaming extension: for each setup, read its
//! station, start its scan (or adopt the one running), receive its frames,
//! ask again for the missing ones, and go on to the next setup.

use std::sync::Arc;
use std::sync::atomic::Ordering;

use super::conn::Conn;
use super::{
    Drop, LinkError, LinkState, Reply, SCAN_DONE, SCAN_STOPPED, ScanProgress, Session, Until,
    frame_count,
};
use crate::cloud::{Pose, Setup};
use crate::scanner::polar::Station;
use crate::scanner::rpc;

/// A reply's values, or the connection ends naming what was refused.
fn ok(reply: Reply, what: &str) -> Result<Vec<String>, Drop> {
    reply.map_err(|rc| Drop::Io(format!("{what} refused ({rc})")))
}

impl Session {
    /// One connection's life: handshake, then scans until all are done.
    pub(super) async fn connection(&mut self) -> Result<(), Drop> {
        let mut conn = self.connect().await?;
        if !self.handshake(&mut conn).await? {
            return match self.config.grid {
                Some(grid) => self.point_by_point(&mut conn, grid).await,
                None => Err(Drop::Fatal(LinkError::NoExtension {
                    address: self.config.address.clone(),
                })),
            };
        }
        loop {
            if self.scan.is_none() {
                self.hold(&mut conn).await?;
                self.begin_setup(&mut conn).await?;
            } else {
                self.resume_stream(&mut conn).await?;
            }
            let state = self.receive_scan(&mut conn).await?;
            if self.stop_sent && state == SCAN_STOPPED {
                // We stopped it before its end: scanned again, whole, on
                // `Start`. (Stopped at the instrument, it counts as done.)
                self.scan = None;
                continue;
            }
            if !self.next_setup(&mut conn).await? {
                return Ok(());
            }
        }
    }

    /// NullProc, the instrument's name for the log and the crew, and
    /// whether it has the streaming extension.
    async fn handshake(&mut self, conn: &mut Conn) -> Result<bool, Drop> {
        ok(
            self.request(conn, rpc::COM_NULL_PROC, vec![]).await?,
            "NullProc",
        )?;
        self.counters.set_state(LinkState::Scanning);
        let first = |reply: Reply, otherwise: &str| {
            reply
                .ok()
                .and_then(|v| v.first().cloned())
                .unwrap_or_else(|| otherwise.into())
        };
        let name = self.request(conn, rpc::CSV_GET_INSTRUMENT_NAME, vec![]);
        let name = first(name.await?, "(unnamed)");
        let serial = self.request(conn, rpc::CSV_GET_INSTRUMENT_NO, vec![]);
        let serial = first(serial.await?, "?");
        tracing::info!("scanner at {}: {name} serial {serial}", self.config.address);
        let extension = self.request(conn, rpc::FEN_GET_EXTENSION, vec![]).await?;
        Ok(extension != Err(rpc::COM_PROC_UNAVAIL))
    }

    /// The current setup's station, and its scan started: the scan being
    /// received from now on.
    async fn begin_setup(&mut self, conn: &mut Conn) -> Result<(), Drop> {
        let (id, station) = self.setup_station(conn).await?;
        let setup = Arc::new(Setup::new(
            id,
            Pose::from_heading(0.0, [station.e0, station.n0, station.h0 + station.hi]),
        ));
        let total = self.start_scan(conn).await?;
        self.counters.setup.store(u64::from(id), Ordering::Relaxed);
        self.counters
            .setup_frames
            .store(total as u64, Ordering::Relaxed);
        self.counters.setup_frames_done.store(0, Ordering::Relaxed);
        self.scan = Some(ScanProgress {
            setup,
            station,
            delivered: vec![false; total],
            done: 0,
        });
        Ok(())
    }

    /// FEN_GetScanSetup: the setup's id and where the scanner stands.
    async fn setup_station(&mut self, conn: &mut Conn) -> Result<(u32, Station), Drop> {
        let v = ok(
            self.request(conn, rpc::FEN_GET_SCAN_SETUP, vec![]).await?,
            "scan setup",
        )?;
        let f: Vec<f64> = v.iter().map(|x| x.parse().unwrap_or(f64::NAN)).collect();
        let [id, e0, n0, h0, hi, orientation] = f[..] else {
            return Err(Drop::Io("malformed scan setup".into()));
        };
        // Frames carry the setup id as 16 bits.
        let whole_id = id.fract() == 0.0 && (0.0..=f64::from(u16::MAX)).contains(&id);
        if !whole_id || !f.iter().all(|v| v.is_finite()) {
            return Err(Drop::Io(format!("malformed scan setup {v:?}")));
        }
        let station = Station {
            e0,
            n0,
            h0,
            hi,
            orientation,
        };
        Ok((id as u32, station))
    }

    /// FEN_StartScan, and how many frames the scan has. A scan already
    /// running (started on a connection that died before its reply) is
    /// adopted: its frames come again from 0.
    async fn start_scan(&mut self, conn: &mut Conn) -> Result<usize, Drop> {
        match self.request(conn, rpc::FEN_START_SCAN, vec![]).await? {
            Ok(v) => {
                let t = v.get(1).and_then(|t| t.parse::<f64>().ok());
                let t = t.ok_or_else(|| Drop::Io(format!("malformed start reply {v:?}")))?;
                frame_count(t, "start scan")
            }
            Err(rpc::GRC_SYSBUSY) => {
                let st = self.status(conn).await?;
                self.resend(conn, 0, u32::MAX as usize).await?;
                frame_count(st.get(6).copied().unwrap_or(0.0), "scan status")
            }
            Err(rc) => Err(Drop::Io(format!("start scan refused ({rc})"))),
        }
    }

    /// Resuming after a reconnect: the live stream from the frame after
    /// the last one in; holes below it are asked for by
    /// [`Session::receive_scan`].
    async fn resume_stream(&mut self, conn: &mut Conn) -> Result<(), Drop> {
        let first = self
            .scan
            .as_ref()
            .and_then(|s| s.delivered.iter().rposition(|d| *d))
            .map_or(0, |last| last + 1);
        self.resend(conn, first, u32::MAX as usize).await
    }

    /// Receives until every frame is in and the scan is over, and returns
    /// the scan's final state. The first time all frames are in, the
    /// status is asked at once; after that at the idle pace, so a slow
    /// scanner is not polled in a tight loop.
    async fn receive_scan(&mut self, conn: &mut Conn) -> Result<u32, Drop> {
        let mut early = true;
        self.stop_sent = false;
        loop {
            if self
                .pump(conn, self.config.idle, Until::Frames { all_in: early })
                .await?
                .is_some()
            {
                continue;
            }
            if self.stop_wanted() && !self.stop_sent {
                // What was sent stays; the holes below it are asked for as
                // usual, then the link holds.
                ok(
                    self.request(conn, rpc::FEN_STOP_SCAN, vec![]).await?,
                    "stop scan",
                )?;
                self.stop_sent = true;
            }
            early = self
                .scan
                .as_ref()
                .is_none_or(|s| s.done < s.delivered.len());
            let st = self.status(conn).await?;
            let state = st.first().copied().unwrap_or(f64::NAN) as u32;
            let live = st.get(3).copied().unwrap_or(0.0) as usize;
            let Some(scan) = self.scan.as_ref() else {
                return Ok(state);
            };
            let missing: Vec<usize> = (0..live.min(scan.delivered.len()))
                .filter(|&i| !scan.delivered[i])
                .collect();
            let finished = state == SCAN_DONE || state == SCAN_STOPPED;
            if missing.is_empty() && finished && scan.done >= live {
                return Ok(state);
            }
            for (a, b) in runs(&missing) {
                self.counters
                    .resent
                    .fetch_add((b - a + 1) as u64, Ordering::Relaxed);
                self.resend(conn, a, b).await?;
            }
        }
    }

    /// FEN_Resend of frames `first..=last`.
    async fn resend(&mut self, conn: &mut Conn, first: usize, last: usize) -> Result<(), Drop> {
        let range = vec![first.to_string(), last.to_string()];
        ok(self.request(conn, rpc::FEN_RESEND, range).await?, "resend")?;
        Ok(())
    }

    /// Counts the setup just scanned, and moves the scanner to the next
    /// one; false when none is left.
    async fn next_setup(&mut self, conn: &mut Conn) -> Result<bool, Drop> {
        self.finished_setups += 1;
        self.counters
            .setups_done
            .store(self.finished_setups as u64, Ordering::Relaxed);
        let st = self.status(conn).await?;
        let remaining = st.get(7).copied().unwrap_or(0.0) as usize;
        let id = self.scan.take().map_or(0, |s| s.setup.id);
        if remaining == 0 {
            return Ok(false);
        }
        ok(
            self.request(conn, rpc::FEN_SET_SCAN_SETUP, vec![(id + 1).to_string()])
                .await?,
            "next setup",
        )?;
        Ok(true)
    }
}

/// Sorted frame numbers as ranges of consecutive ones, `(first, last)`.
fn runs(frames: &[usize]) -> Vec<(usize, usize)> {
    let mut ranges: Vec<(usize, usize)> = Vec::new();
    for &m in frames {
        match ranges.last_mut() {
            Some((_, end)) if *end + 1 == m => *end = m,
            _ => ranges.push((m, m)),
        }
    }
    ranges
}

#[cfg(test)]
mod tests {
    use super::runs;

    #[test]
    fn missing_frames_are_asked_for_as_ranges_of_consecutive_ones() {
        assert_eq!(runs(&[]), vec![]);
        assert_eq!(runs(&[3]), vec![(3, 3)]);
        assert_eq!(runs(&[0, 1, 2, 5, 7, 8]), vec![(0, 2), (5, 5), (7, 8)]);
    }
}
