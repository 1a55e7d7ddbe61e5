//! STATUS: the link's and the fitting stage's counters gathered into one
//! message, with rates over the last interval. Refreshed by a task of its
//! own; clients read the latest through a watch channel.

use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use serde::Serialize;
use tokio::sync::watch;

use super::folder::{FailedFile, FolderReport};
use super::live::FitCounters;
use crate::scanner::link::{LinkCounters, LinkState};

#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct Status {
    pub scanner: LinkState,
    pub address: String,
    /// Why the link failed, when it did.
    pub error: Option<String>,
    pub points_received: u64,
    pub points_per_second: f64,
    pub points_stored: u64,
    pub frames: u64,
    /// Frames asked for again after a CRC error or a gap.
    pub frames_resent: u64,
    /// Frames that arrived damaged or not at all (then asked for again).
    pub frames_lost: u64,
    pub crc_errors: u64,
    pub skipped_bytes: u64,
    pub reconnects: u64,
    pub setup: u64,
    pub setups_done: u64,
    /// Fraction of the current setup's sweep received.
    pub setup_progress: f64,
    /// Seconds until the current setup's sweep is in, at the rate of the
    /// last minute; `None` while it cannot be told.
    pub eta_seconds: Option<f64>,
    pub plan_version: u64,
    pub refits: u64,
    /// Duration of the last full refit, seconds.
    pub refit_seconds: f64,
    /// Stored points since the last refit near no wall, ceiling or floor.
    pub unexplained: u64,
    pub clients: u64,
    pub uptime_seconds: f64,
    pub journal: JournalState,
    /// Why the journal failed, while it has.
    pub journal_error: Option<String>,
    /// Journal writes and syncs that failed since the start.
    pub journal_errors: u64,
    /// The footprint's share with ceiling seen, floor seen, and both, as
    /// of the last refit (protocol/client.md); `None` before one.
    pub coverage: Option<crate::suggest::coverage::InteriorCoverage>,
    /// A watched folder (`dir://`): files taken since the start...
    #[serde(skip_serializing_if = "Option::is_none")]
    pub files_taken: Option<u64>,
    /// ...and the latest that could not be read, with why.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub files_failed: Option<Vec<FailedFile>>,
}

/// Whether stored points reach the disk.
#[derive(Debug, Clone, Copy, Default, Serialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum JournalState {
    /// No state directory: nothing is journaled.
    #[default]
    None,
    Ok,
    /// Writing or syncing failed: points since are not counted as stored;
    /// the journal is reopened and written again at the sync pace.
    Failed,
}

/// Everything a status is made from.
pub struct Sources {
    pub address: String,
    pub link: Arc<LinkCounters>,
    pub fit: Arc<FitCounters>,
    pub error: Arc<std::sync::Mutex<Option<String>>>,
    pub clients: Arc<std::sync::atomic::AtomicU64>,
    /// The daemon keeps a journal.
    pub journal: bool,
    pub folder: Option<Arc<FolderReport>>,
}

impl Sources {
    pub fn read(&self, started: Instant) -> Status {
        let l = &self.link;
        let f = &self.fit;
        let get = |a: &std::sync::atomic::AtomicU64| a.load(Ordering::Relaxed);
        let journal_error = f
            .journal_failure
            .lock()
            .map(|e| e.clone())
            .unwrap_or_default();
        Status {
            scanner: l.state(),
            address: self.address.clone(),
            error: self.error.lock().map(|e| e.clone()).unwrap_or_default(),
            points_received: get(&f.received),
            points_per_second: 0.0,
            points_stored: get(&f.stored),
            frames: get(&l.frames),
            frames_resent: get(&l.resent),
            frames_lost: get(&l.crc_errors) + get(&l.gaps),
            crc_errors: get(&l.crc_errors),
            skipped_bytes: get(&l.skipped_bytes),
            reconnects: get(&l.reconnects),
            setup: get(&l.setup),
            setups_done: get(&l.setups_done),
            setup_progress: l.setup_progress(),
            eta_seconds: None,
            plan_version: get(&f.version),
            refits: get(&f.refits),
            refit_seconds: get(&f.last_refit_us) as f64 / 1e6,
            unexplained: get(&f.unexplained),
            clients: get(&self.clients),
            uptime_seconds: started.elapsed().as_secs_f64(),
            journal: match (self.journal, &journal_error) {
                (false, _) => JournalState::None,
                (true, None) => JournalState::Ok,
                (true, Some(_)) => JournalState::Failed,
            },
            journal_error,
            journal_errors: get(&f.journal_errors),
            coverage: f.interior.lock().map(|c| *c).unwrap_or_default(),
            files_taken: self.folder.as_ref().map(|r| get(&r.files_taken)),
            files_failed: self
                .folder
                .as_ref()
                .map(|r| r.failed.lock().map(|f| f.clone()).unwrap_or_default()),
        }
    }
}

/// Refreshes the status every `every` (and at once when `refresh` rings),
/// with the rate over that interval.
pub async fn run(
    sources: Sources,
    tx: watch::Sender<Arc<Status>>,
    every: Duration,
    refresh: Arc<tokio::sync::Notify>,
) {
    let started = Instant::now();
    let mut ticker = tokio::time::interval(every);
    let mut last: Option<(Instant, u64)> = None;
    let mut eta = Eta::default();
    let mut told = started;
    loop {
        tokio::select! {
            _ = ticker.tick() => {}
            _ = refresh.notified() => {}
        }
        let mut s = sources.read(started);
        let now = Instant::now();
        if let Some((t, n)) = last {
            let dt = (now - t).as_secs_f64();
            if dt > 0.0 {
                s.points_per_second = (s.points_received.saturating_sub(n)) as f64 / dt;
            }
        }
        last = Some((now, s.points_received));
        s.eta_seconds = eta.update(now, &s);
        if now.duration_since(told) >= Duration::from_secs(1) {
            super::notify::notify(&format!(
                "STATUS=scanner {:?}, {:.2} M points/s, {} points stored, plan v{}",
                s.scanner,
                s.points_per_second / 1e6,
                s.points_stored,
                s.plan_version
            ));
            told = now;
        }
        tx.send_replace(Arc::new(s));
    }
}

/// The time left in a setup's sweep, from its progress over a sliding
/// window: a plain instrument's pace (seconds per direction) and a
/// streaming scanner's alike, without assuming either.
#[derive(Default)]
struct Eta {
    setup: u64,
    samples: std::collections::VecDeque<(Instant, f64)>,
}

impl Eta {
    const WINDOW: Duration = Duration::from_secs(60);
    /// Less progress than this (time or fraction) tells no rate yet.
    const SHORTEST: Duration = Duration::from_secs(1);

    fn update(&mut self, now: Instant, s: &Status) -> Option<f64> {
        match s.scanner {
            LinkState::Finished => return Some(0.0),
            LinkState::Stopped | LinkState::Failed => {
                self.samples.clear();
                return None;
            }
            _ => {}
        }
        let p = s.setup_progress;
        let restarted = self.samples.back().is_some_and(|&(_, last)| p < last);
        if s.setup != self.setup || restarted {
            self.samples.clear();
            self.setup = s.setup;
        }
        self.samples.push_back((now, p));
        while self
            .samples
            .front()
            .is_some_and(|&(t, _)| now - t > Self::WINDOW)
        {
            self.samples.pop_front();
        }
        let &(t0, p0) = self.samples.front()?;
        let (dt, dp) = ((now - t0).as_secs_f64(), p - p0);
        if dt < Self::SHORTEST.as_secs_f64() || dp <= 0.0 {
            return None;
        }
        Some((1.0 - p).max(0.0) * dt / dp)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(setup: u64, progress: f64) -> Status {
        Status {
            scanner: LinkState::Scanning,
            setup,
            setup_progress: progress,
            ..Status::default()
        }
    }

    #[test]
    fn the_eta_comes_from_the_rate_of_progress() {
        let mut eta = Eta::default();
        let t = Instant::now();
        assert_eq!(eta.update(t, &at(0, 0.0)), None, "no rate yet");
        // 20 % in 5 s: the other 80 % take 20 s.
        let e = eta.update(t + Duration::from_secs(5), &at(0, 0.2)).unwrap();
        assert!((e - 20.0).abs() < 1e-9, "{e}");
        // A new setup starts over.
        assert_eq!(eta.update(t + Duration::from_secs(6), &at(1, 0.01)), None);
        let done = Status {
            scanner: LinkState::Finished,
            ..at(1, 1.0)
        };
        assert_eq!(eta.update(t + Duration::from_secs(7), &done), Some(0.0));
    }
}
