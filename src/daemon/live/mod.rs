//! The fitting stage: a thread of its own that owns the point store, the
//! journal and the fitting state. Batches arrive through a bounded
//! crossbeam channel; plans leave as immutable versioned snapshots through
//! a `tokio::sync::watch`, so no client can slow the scanner or the fit.
//!
//! Between full refits, walls are updated point by point (tracker.rs) and
//! a plan is published at most every `publish_interval`. A full refit runs
//! on a worker thread over a copy of the store when the store has grown by
//! a fixed fraction or enough points are unexplained, so refits cost O(1)
//! amortised per point. When the scan ends, or a watched folder has no
//! file waiting, one last refit over every stored point makes the live
//! plan the batch plan of the same points, published as complete.
//!
//! `run` is the thread's loop, `refit` one refit's thread.

mod refit;
mod run;

pub(crate) use refit::lower_priority;

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime};

use tokio::sync::watch;

use super::histogram::Histogram;
use super::journal::{Event as JournalEvent, Journal};
use super::stages::{Stage as Step, StageClock};
use super::store::Store;
use super::tracker::Tracker;
use crate::cloud::Batch;
use crate::fit::{Params, Plan, PointCounts, fit_default, plan_setups};

/// The first refit waits for this many stored points, or...
const FIRST_REFIT: usize = 5_000;
/// ...at a slow instrument's pace, for this many and `refit_interval`.
const FEWEST_TO_FIT: usize = 50;
/// Refits called for by time alone take at most this share of a core.
const TIME_FLOOR_DUTY: u32 = 10;
/// Journal records reach the operating system, and then the disk, at
/// least this often.
const FLUSH_EVERY: Duration = Duration::from_millis(100);
/// The last sync of a scan (or of a shutdown) is waited for this long.
const LAST_SYNC: Duration = Duration::from_secs(3);

#[derive(Debug, Clone)]
pub struct LiveConfig {
    pub voxel: f64,
    pub publish_interval: Duration,
    pub refit_growth: f64,
    pub refit_unexplained: f64,
    /// New points wait at most this long for a refit, however few.
    pub refit_interval: Duration,
}

/// The latest suggested setups (`fenestra suggest` on the live store):
/// recomputed with the refit after a setup ends, when the scan ends, and
/// when a client asks.
#[derive(Debug, Default)]
pub struct Suggested {
    /// Stored points they were computed from (0: none yet).
    pub points: u64,
    /// `{"suggestions":[...],"seen":{...}}` (protocol/plan.md).
    pub json: String,
}

/// Where suggestions leave the fitting stage, and where a client asks.
#[derive(Clone)]
pub struct SuggestChannel {
    pub tx: Arc<watch::Sender<Arc<Suggested>>>,
    pub asked: Arc<AtomicBool>,
}

impl SuggestChannel {
    /// Suggestions for `plan` of `input`, the current setup the last:
    /// published by the refit thread after its plan, which never waits.
    fn make(&self, plan: &Plan, input: &crate::fit::FitInput) {
        let Some(&at) = input.setups.last() else {
            return;
        };
        let found = crate::suggest::suggest(plan, input, at, &Default::default());
        match serde_json::to_string(&found) {
            Ok(json) => {
                self.tx.send_replace(Arc::new(Suggested {
                    points: input.points.len() as u64,
                    json,
                }));
            }
            Err(e) => tracing::error!("suggestions: {e}"),
        }
    }
}
/// One published plan. Immutable: shared by every client.
#[derive(Debug)]
pub struct Snapshot {
    pub version: u64,
    pub time: SystemTime,
    pub plan: Plan,
    /// The plan's JSON, serialised once for all clients.
    pub json: String,
    /// The last plan of a finished scan.
    pub complete: bool,
    /// Points per plan cell, per story (a JSON array of
    /// [`StoryCoverage`](super::coverage::StoryCoverage)), as of
    /// `coverage_version`: rebuilt at most every [`COVERAGE_EVERY`].
    pub coverage_json: Arc<str>,
    pub coverage_version: u64,
}

impl Snapshot {
    pub fn empty() -> Snapshot {
        let plan = plan_without_walls();
        Snapshot {
            version: 0,
            time: SystemTime::now(),
            json: serde_json::to_string(&plan).unwrap_or_default(),
            plan,
            complete: false,
            coverage_json: "[]".into(),
            coverage_version: 0,
        }
    }
}

/// Coverage grids are rebuilt at most this often (they change slowly and
/// cost a pass over the coverage cells).
pub const COVERAGE_EVERY: Duration = Duration::from_secs(1);

/// Upper bounds of the refit-duration histogram, seconds (`/metrics`).
const REFIT_BUCKETS: [f64; 8] = [0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0];

/// What the fitting stage tells STATUS and `/metrics`.
#[derive(Debug, Default)]
pub struct FitCounters {
    /// How long full refits take.
    pub refit_seconds: Histogram,
    /// Per batch, from its arrival to the first plan that includes it.
    pub plan_latency: Histogram,
    /// Where the time goes.
    pub stages: StageClock,
    pub received: AtomicU64,
    /// In the store and, when there is a journal, flushed to it.
    pub stored: AtomicU64,
    pub refits: AtomicU64,
    pub last_refit_us: AtomicU64,
    pub version: AtomicU64,
    pub unexplained: AtomicU64,
    pub journal_errors: AtomicU64,
    /// Why the journal failed, while it has (STATUS `journal_error`).
    pub journal_failure: Mutex<Option<String>>,
    /// The interior's coverage as of the last refit (STATUS `coverage`).
    pub interior: Mutex<Option<crate::suggest::coverage::InteriorCoverage>>,
    pub memory_bytes: AtomicU64,
}

impl FitCounters {
    pub fn new() -> FitCounters {
        FitCounters {
            refit_seconds: Histogram::new(REFIT_BUCKETS.to_vec()),
            plan_latency: Histogram::decades(0.001, 30.0),
            ..FitCounters::default()
        }
    }

    /// What the journal's writer reports.
    fn journal(&self, event: JournalEvent) {
        let failure = |why: Option<String>| {
            if let Ok(mut slot) = self.journal_failure.lock() {
                *slot = why;
            }
        };
        match event {
            // Never backwards: a restored store may have counted more.
            JournalEvent::Durable(n) => {
                self.stored.fetch_max(n, Ordering::Relaxed);
            }
            JournalEvent::Failed(why) => {
                self.journal_errors.fetch_add(1, Ordering::Relaxed);
                failure(Some(why));
            }
            JournalEvent::Recovered => failure(None),
        }
    }
}

/// For benchmarks: per batch, seconds from its arrival to the first plan
/// that includes it.
pub type Latencies = Arc<Mutex<Vec<f64>>>;

pub struct Stage {
    config: LiveConfig,
    store: Store,
    tracker: Tracker,
    journal: Option<Journal>,
    /// The last refit's plan (walls as of the refit) and the store length
    /// it covered.
    base: Option<Plan>,
    covered: usize,
    plans: watch::Sender<Arc<Snapshot>>,
    counters: Arc<FitCounters>,
    latencies: Option<Latencies>,
    /// Arrival times of batches not yet in a published plan.
    waiting: Vec<Instant>,
    dirty: bool,
    /// When coverage was last built (the latest snapshot holds it).
    coverage_built: Option<Instant>,
    /// When the last refit was adopted (or the stage started), and what
    /// it took: the time floor's clock.
    last_refit: (Instant, Duration),
    suggest: SuggestChannel,
    /// A setup ended (or the scan did) since suggestions were made.
    suggest_due: bool,
}

impl Stage {
    pub fn new(
        config: LiveConfig,
        journal: Option<Journal>,
        plans: watch::Sender<Arc<Snapshot>>,
        counters: Arc<FitCounters>,
        latencies: Option<Latencies>,
        suggest: SuggestChannel,
    ) -> Stage {
        Stage {
            store: Store::new(config.voxel),
            config,
            tracker: Tracker::default(),
            journal,
            base: None,
            covered: 0,
            plans,
            counters,
            latencies,
            waiting: Vec::new(),
            dirty: false,
            coverage_built: None,
            last_refit: (Instant::now(), Duration::ZERO),
            suggest,
            suggest_due: false,
        }
    }

    /// Points from a journal: into the store (not written again), fitted
    /// and published before anything new is taken, so a restarted daemon
    /// shows the plan it had at once.
    pub fn restore(&mut self, batches: Vec<Batch>) {
        if batches.is_empty() {
            return;
        }
        for b in &batches {
            self.store.insert(b);
        }
        self.counters
            .received
            .store(self.store.received, Ordering::Relaxed);
        self.counters
            .stored
            .store(self.store.len() as u64, Ordering::Relaxed);
        let clock = Instant::now();
        let plan = fit_default(
            &self.store.freeze().to_fit_input(Params::default().cell),
            &Params::default(),
        );
        self.adopt(plan, self.store.len(), clock.elapsed());
        self.publish(false);
    }

    fn ingest(&mut self, batch: Batch) {
        let setups = self.store.setups();
        let clock = &self.counters.stages;
        let kept = clock.time(Step::Insert, || self.store.insert(&batch));
        // A new setup begins: the one before has ended.
        self.suggest_due |= setups > 0 && self.store.setups() > setups;
        if let Some(j) = self.journal.as_mut()
            && !kept.is_empty()
        {
            clock.time(Step::Journal, || {
                let points: Vec<_> = kept.iter().map(|&k| batch.points[k]).collect();
                j.append(&batch.setup, &points);
            });
        }
        clock.time(Step::Tracker, || {
            self.tracker
                .offer(kept.iter().map(|&k| batch.points[k].xyz()))
        });
        self.counters
            .received
            .store(self.store.received, Ordering::Relaxed);
        if self.journal.is_none() {
            self.counters
                .stored
                .store(self.store.len() as u64, Ordering::Relaxed);
        }
        self.waiting.push(Instant::now());
        self.dirty = true;
    }

    /// The journal's new records to its writer, which makes them durable
    /// and only then counts them stored. `last` waits for the disk.
    fn flush(&mut self, last: bool) {
        let n = self.store.len() as u64;
        if let Some(j) = self.journal.as_mut() {
            if !last {
                j.flush(n);
            } else if let Err(e) = j.sync(n, LAST_SYNC) {
                tracing::error!("journal {}: the last sync: {e}", j.path().display());
            }
        }
    }

    /// Enough has changed: the store grew by a fraction, or many points
    /// are near no wall, or (a slow instrument's few points) new points
    /// have waited `refit_interval` and refits by time stay a small share
    /// of a core.
    fn wants_refit(&self) -> bool {
        let n = self.store.len();
        if n < FEWEST_TO_FIT || n == self.covered {
            return false;
        }
        let (at, took) = self.last_refit;
        let waited = at.elapsed() >= self.config.refit_interval.max(took * TIME_FLOOR_DUTY);
        if n < FIRST_REFIT {
            return waited;
        }
        let grown = n as f64 >= self.covered as f64 * (1.0 + self.config.refit_growth);
        let unexplained = self.tracker.unexplained as f64
            >= self.config.refit_unexplained * n as f64
            && self.tracker.unexplained >= 1000;
        self.base.is_none() || grown || unexplained || waited
    }

    /// Takes a refit of the first `covered` points: its walls replace the
    /// tracked ones, which then take the points stored since.
    fn adopt(&mut self, plan: Plan, covered: usize, took: Duration) {
        let c = &self.counters;
        c.refits.fetch_add(1, Ordering::Relaxed);
        c.last_refit_us
            .store(took.as_micros() as u64, Ordering::Relaxed);
        c.refit_seconds.observe(took.as_secs_f64());
        let clock = Instant::now();
        let plan = self.tracker.reset(plan);
        self.tracker.offer(self.store.points_from(covered));
        tracing::debug!(
            "adopted a refit of {covered} points; {} since offered in {:.3} s",
            self.store.len() - covered,
            clock.elapsed().as_secs_f64()
        );
        self.base = Some(plan);
        self.covered = covered;
        self.dirty = true;
        self.last_refit = (Instant::now(), took);
    }

    fn publish(&mut self, complete: bool) {
        let counters = self.counters.clone();
        counters
            .stages
            .time(Step::Publish, || self.publish_now(complete));
    }

    fn publish_now(&mut self, complete: bool) {
        let mut plan = match self.base.as_ref() {
            Some(base) => {
                let mut p = base.clone();
                p.walls = self.tracker.walls();
                p
            }
            None => plan_without_walls(),
        };
        let base = self.base.as_ref().map(|b| b.points).unwrap_or_default();
        plan.points = PointCounts {
            total: self.store.len() as u64,
            explained: base.explained + self.tracker.explained,
            // As of the last refit: new points are judged when refitted.
            outliers: base.outliers,
        };
        plan.setups = plan_setups(&self.store.positions);
        plan.extent = extent(&self.store);
        let version = self.plans.borrow().version + 1;
        let stale = self
            .coverage_built
            .is_none_or(|t| t.elapsed() >= COVERAGE_EVERY);
        let (coverage_json, coverage_version) = if complete || stale {
            let grids = self.store.coverage.grids(&plan.stories);
            self.coverage_built = Some(Instant::now());
            let json = serde_json::to_string(&grids).unwrap_or_else(|_| "[]".into());
            (Arc::from(json), version)
        } else {
            let last = self.plans.borrow();
            (last.coverage_json.clone(), last.coverage_version)
        };
        let snapshot = Snapshot {
            version,
            time: SystemTime::now(),
            json: serde_json::to_string(&plan).unwrap_or_default(),
            plan,
            complete,
            coverage_json,
            coverage_version,
        };
        self.plans.send_replace(Arc::new(snapshot));
        self.counters.version.store(version, Ordering::Relaxed);
        self.counters
            .unexplained
            .store(self.tracker.unexplained, Ordering::Relaxed);
        self.counters.memory_bytes.store(
            (self.store.bytes_per_point() * self.store.len() as f64) as u64,
            Ordering::Relaxed,
        );
        let now = Instant::now();
        let waited: Vec<f64> = self
            .waiting
            .drain(..)
            .map(|t| (now - t).as_secs_f64())
            .collect();
        for w in &waited {
            self.counters.plan_latency.observe(*w);
        }
        if let Some(l) = &self.latencies {
            l.lock().unwrap_or_else(|e| e.into_inner()).extend(waited);
        }
        self.dirty = false;
    }
}

/// A plan with nothing fitted yet, before the first refit (`publish`
/// fills in counts, setups and extent).
fn plan_without_walls() -> Plan {
    Plan {
        method: "default".into(),
        parameters: serde_json::to_value(Params::default()).unwrap_or_default(),
        stories: Vec::new(),
        walls: Vec::new(),
        ceilings: Vec::new(),
        points: PointCounts::default(),
        setups: Vec::new(),
        extent: [0.0; 4],
        rooms: Vec::new(),
    }
}

fn extent(store: &Store) -> [f64; 4] {
    if store.is_empty() {
        [0.0; 4]
    } else {
        store.extent
    }
}
