//! Where the fitting stage's time goes, summed per stage since the start:
//! what `/metrics` reports as `fenestra_stage_seconds_total{stage=...}`,
//! and what `bench ingest --external` prints as its split.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// Into the voxel store: deduplication, coverage counts.
    Insert,
    /// Encoding journal records (the writer thread writes and syncs).
    Journal,
    /// Incremental wall updates between refits.
    Tracker,
    /// Building and publishing plan snapshots (JSON, coverage).
    Publish,
    /// A refit's copy of the stored points.
    RefitCopy,
    /// The refit itself (on its own thread, on both cores).
    Refit,
    /// Suggestions and interior coverage after a refit.
    Suggest,
}

impl Stage {
    pub const ALL: [Stage; 7] = [
        Stage::Insert,
        Stage::Journal,
        Stage::Tracker,
        Stage::Publish,
        Stage::RefitCopy,
        Stage::Refit,
        Stage::Suggest,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Stage::Insert => "insert",
            Stage::Journal => "journal",
            Stage::Tracker => "tracker",
            Stage::Publish => "publish",
            Stage::RefitCopy => "refit_copy",
            Stage::Refit => "refit",
            Stage::Suggest => "suggest",
        }
    }
}

/// Microseconds per stage.
#[derive(Debug, Default)]
pub struct StageClock {
    micros: [AtomicU64; 7],
}

impl StageClock {
    /// `f`, timed as `stage`.
    pub fn time<T>(&self, stage: Stage, f: impl FnOnce() -> T) -> T {
        let clock = Instant::now();
        let out = f();
        self.micros[stage as usize]
            .fetch_add(clock.elapsed().as_micros() as u64, Ordering::Relaxed);
        out
    }

    pub fn seconds(&self, stage: Stage) -> f64 {
        self.micros[stage as usize].load(Ordering::Relaxed) as f64 / 1e6
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_stage_sums_its_own_time() {
        let clock = StageClock::default();
        let got = clock.time(Stage::Tracker, || {
            std::thread::sleep(std::time::Duration::from_millis(20));
            7
        });
        assert_eq!(got, 7);
        assert!(clock.seconds(Stage::Tracker) >= 0.02);
        assert_eq!(clock.seconds(Stage::Insert), 0.0);
    }
}
