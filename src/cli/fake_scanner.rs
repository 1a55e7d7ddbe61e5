//! `fenestra fake-scanner (--building FILE.toml | --replay SCAN)`: a
//! simulated instrument on TCP speaking protocol/scanner.md, with fault
//! injection. Prints `listening on ADDR` once it accepts connections.

use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;

use clap::Args;
use fenestra::building::Building;
use fenestra::io;
use fenestra::scanner::fake::{FakeConfig, FakeScanner, Faults};
use fenestra::scanner::sources;
use fenestra::simulate::Simulation;

use super::{Failure, Global};

#[derive(Args)]
#[command(group(clap::ArgGroup::new("source").required(true).args(["building", "replay"])))]
pub struct FakeScannerArgs {
    /// Simulate this building model and serve its setups.
    #[arg(long)]
    building: Option<PathBuf>,
    /// Serve a recorded scan (any readable format), setup by setup.
    #[arg(long)]
    replay: Option<PathBuf>,
    #[arg(long, default_value = "127.0.0.1:0", conflicts_with = "pty")]
    listen: String,
    /// Serve a pseudo-terminal instead of TCP; prints `serial on PATH`.
    #[arg(long)]
    pty: bool,
    /// Points per second, or `max`.
    #[arg(long, default_value = "max")]
    rate: String,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// About this many returns from the simulation.
    #[arg(long)]
    points: Option<usize>,
    #[arg(long, default_value_t = 1024)]
    points_per_frame: usize,
    /// Fraction of frames dropped.
    #[arg(long, default_value_t = 0.0)]
    drop: f64,
    /// Fraction of frame bytes corrupted.
    #[arg(long, default_value_t = 0.0)]
    corrupt: f64,
    /// Probability per frame of garbage before it.
    #[arg(long, default_value_t = 0.0)]
    garbage: f64,
    /// Close each connection after this many frames.
    #[arg(long)]
    close_after: Option<u64>,
    /// Stall once per connection after this many frames...
    #[arg(long)]
    stall_after: Option<u64>,
    /// ...for this many milliseconds.
    #[arg(long, default_value_t = 2000)]
    stall_ms: u64,
    /// Answer as a plain GeoCOM instrument without the streaming extension.
    #[arg(long)]
    plain: bool,
}

pub fn run(_global: &Global, args: FakeScannerArgs) -> Result<(), Failure> {
    let bad = |e: anyhow::Error| Failure { error: e, code: 2 };
    let rate = match args.rate.as_str() {
        "max" => None,
        r => Some(r.parse::<f64>().ok().filter(|v| *v > 0.0).ok_or_else(|| {
            bad(anyhow::anyhow!(
                "--rate: a positive number or max, not {r:?}"
            ))
        })?),
    };
    let setups = match (&args.building, &args.replay) {
        (Some(path), _) => {
            let building = Building::load(path).map_err(|e| bad(e.into()))?;
            let mut sim = Simulation::new(building, args.seed);
            if let Some(n) = args.points {
                sim.aim_for_points(n);
            }
            sources::from_simulation(&sim.run())
        }
        (None, Some(path)) => sources::from_scan(&io::read_scan(path, None)?.0),
        (None, None) => return Err(bad(anyhow::anyhow!("--building or --replay is required"))),
    };
    let config = FakeConfig {
        faults: Faults {
            drop: args.drop,
            corrupt: args.corrupt,
            garbage: args.garbage,
            close_after: args.close_after,
            stall: args
                .stall_after
                .map(|n| (n, Duration::from_millis(args.stall_ms))),
            plain: args.plain,
        },
        rate,
        seed: args.seed,
        points_per_frame: args.points_per_frame,
        ..FakeConfig::default()
    };
    let runtime = tokio::runtime::Runtime::new().map_err(Failure::runtime)?;
    runtime.block_on(async move {
        let scanner = FakeScanner::new(setups, config);
        if args.pty {
            let (master, path) = fenestra::scanner::pty::open().map_err(Failure::runtime)?;
            println!("serial on {}", path.display());
            let _ = std::io::stdout().flush();
            return scanner.connection(master).await.map_err(Failure::runtime);
        }
        let listener = tokio::net::TcpListener::bind(&args.listen)
            .await
            .map_err(|e| bad(anyhow::anyhow!("--listen {}: {e}", args.listen)))?;
        let addr = listener.local_addr().map_err(Failure::runtime)?;
        println!("listening on {addr}");
        let _ = std::io::stdout().flush();
        scanner.serve(listener).await.map_err(Failure::runtime)
    })
}
