//! `fenestra bench ingest`: the daemon end to end in this process. A fake
//! scanner at full speed over loopback TCP, the scanner link, the voxel
//! store, the journal and the incremental fitting; prints the sustained
//! ingest rate, plan latency (arrival of a batch to the first published
//! plan that includes it) and memory per stored point. With `--external`
//! the daemon and the fake scanner run as processes of their own
//! (`external.rs`).

use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use clap::Args;
use fenestra::building::Building;
use fenestra::daemon::{Config, Daemon, Hooks};
use fenestra::scanner::fake::{FakeConfig, FakeScanner, FakeSetup};
use fenestra::scanner::frame::MAX_POINTS;
use fenestra::scanner::sources;
use fenestra::simulate::Simulation;

use super::memory_mb;
use crate::cli::Failure;

#[derive(Args)]
pub struct IngestArgs {
    /// The building scanned.
    #[arg(long, default_value = "fixtures/buildings/c_four_sides.toml")]
    building: PathBuf,
    /// Points simulated, one run per size.
    #[arg(long, value_delimiter = ',', default_values_t = [1_000_000usize, 10_000_000])]
    sizes: Vec<usize>,
    /// Deduplication voxel, m.
    #[arg(long, default_value_t = 0.01)]
    voxel: f64,
    /// Without the journal.
    #[arg(long)]
    no_journal: bool,
    /// Growth of the store that triggers a full refit (fit.refit_growth).
    #[arg(long, default_value_t = 0.25)]
    refit_growth: f64,
    /// Unexplained fraction that triggers a full refit.
    #[arg(long, default_value_t = 0.05)]
    refit_unexplained: f64,
    /// The simulation's seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// `fenestra serve` and `fenestra fake-scanner` as separate processes,
    /// timed from outside (the daemon's own settings; only --building,
    /// --sizes and --seed apply).
    #[arg(long)]
    external: bool,
}

pub fn run(args: IngestArgs) -> Result<(), Failure> {
    if args.external {
        return super::external::run(&args.building, &args.sizes, args.seed);
    }
    let building = Building::load(&args.building).map_err(|e| Failure {
        error: e.into(),
        code: 2,
    })?;
    println!(
        "{:>10} {:>10} {:>9} {:>10} {:>9} {:>9} {:>7} {:>8} {:>9}",
        "simulated",
        "stored",
        "ingest",
        "final plan",
        "lat p50",
        "lat p99",
        "refits",
        "B/point",
        "peak RSS"
    );
    for &size in &args.sizes {
        let mut sim = Simulation::new(building.clone(), args.seed);
        sim.aim_for_points(size);
        let setups = sources::from_simulation(&sim.run());
        let expected: u64 = setups
            .iter()
            .map(|s| s.points.iter().filter(|p| p.distance.is_some()).count() as u64)
            .sum();
        let state = std::env::temp_dir().join(format!("fenestra-bench-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&state);
        let runtime = tokio::runtime::Runtime::new().map_err(Failure::runtime)?;
        let row = runtime.block_on(one_scan(&args, setups, expected, &state))?;
        println!("{row}");
        let _ = std::fs::remove_dir_all(&state);
    }
    Ok(())
}

/// The row of one scan of `setups` (`expected` returns) streamed by the
/// fake scanner into the daemon, its journal in `state`.
async fn one_scan(
    args: &IngestArgs,
    setups: Vec<FakeSetup>,
    expected: u64,
    state: &std::path::Path,
) -> Result<String, Failure> {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .map_err(Failure::runtime)?;
    let address = listener.local_addr().map_err(Failure::runtime)?;
    let fake = FakeConfig {
        points_per_frame: MAX_POINTS,
        ..FakeConfig::default()
    };
    tokio::spawn(FakeScanner::new(setups, fake).serve(listener));
    let mut config = Config::default();
    config.scanner.address = format!("tcp://{address}");
    config.listen.tcp = String::new();
    config.store.voxel = args.voxel;
    config.fit.refit_growth = args.refit_growth;
    config.fit.refit_unexplained = args.refit_unexplained;
    config.state_dir = (!args.no_journal).then(|| state.to_path_buf());
    let latencies = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let start = Instant::now();
    let hooks = Hooks {
        latencies: Some(latencies.clone()),
    };
    let daemon = Daemon::start(config, hooks)
        .await
        .map_err(Failure::runtime)?;
    let ingested = until_complete(&daemon, expected).await;
    let total = start.elapsed();
    let received = daemon.fit.received.load(Ordering::Relaxed);
    let stored = daemon.fit.stored.load(Ordering::Relaxed);
    let mut l = latencies.lock().map(|l| l.clone()).unwrap_or_default();
    l.sort_by(f64::total_cmp);
    let q = |f: f64| {
        l.get(((l.len() as f64 - 1.0) * f).round() as usize)
            .copied()
            .unwrap_or(f64::NAN)
    };
    let bytes = daemon.fit.memory_bytes.load(Ordering::Relaxed) as f64 / stored.max(1) as f64;
    Ok(format!(
        "{:>10} {:>10} {:>6.2} M/s {:>8.2} s {:>6.0} ms {:>6.0} ms {:>7} {:>8.0} {:>6.0} MB",
        received,
        stored,
        received as f64 / ingested.unwrap_or(total).as_secs_f64() / 1e6,
        total.as_secs_f64(),
        q(0.5) * 1e3,
        q(0.99) * 1e3,
        daemon.fit.refits.load(Ordering::Relaxed),
        bytes,
        memory_mb().0,
    ))
}

/// Waits for the daemon's complete plan; the ingest time, from the first
/// point in to the last (`expected`) point stored, if both were seen.
async fn until_complete(daemon: &Daemon, expected: u64) -> Option<Duration> {
    let mut plans = daemon.plans.clone();
    let (mut first, mut last) = (None, None);
    while !plans.borrow_and_update().complete {
        let stored = daemon.fit.received.load(Ordering::Relaxed);
        if first.is_none() && stored > 0 {
            first = Some(Instant::now());
        }
        if last.is_none() && stored >= expected {
            last = Some(Instant::now());
        }
        let _ = tokio::time::timeout(Duration::from_millis(2), plans.changed()).await;
    }
    Some(last? - first?)
}
