//! `fenestra demo`: the whole product on one machine. A fake scanner on a
//! building compiled into the binary (fixtures/buildings/a_office.toml)
//! and a daemon connected to it; prints where to watch and runs until
//! Ctrl-C (or, with `--until-done`, until the plan of the finished scan).

use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;

use clap::Args;
use fenestra::building::Building;
use fenestra::daemon::config::LogFormat;
use fenestra::daemon::{Config, Daemon, Hooks};
use fenestra::scanner::fake::{FakeConfig, FakeScanner};
use fenestra::scanner::sources;
use fenestra::simulate::Simulation;

use super::{Failure, Global};

const BUILDING: &str = include_str!("../../fixtures/buildings/a_office.toml");

#[derive(Args)]
pub struct DemoArgs {
    /// Another building model instead of the built-in office.
    #[arg(long)]
    building: Option<PathBuf>,
    /// The client protocol's address.
    #[arg(long, default_value = "127.0.0.1:2948")]
    listen: String,
    /// The field page's address.
    #[arg(long, default_value = "127.0.0.1:2949")]
    http: String,
    /// Points per second from the fake scanner (a real one: 0.1 to 2 M).
    #[arg(long, default_value_t = 100_000.0)]
    rate: f64,
    /// About this many points in the scan.
    #[arg(long, default_value_t = 600_000)]
    points: usize,
    /// Keep the journal here (a temporary directory otherwise).
    #[arg(long)]
    state_dir: Option<PathBuf>,
    /// Print the final summary and exit once the scan is done.
    #[arg(long)]
    until_done: bool,
}

pub fn run(global: &Global, args: DemoArgs) -> Result<(), Failure> {
    super::init_logging(global, LogFormat::Text, "warn");
    let bad = |e: anyhow::Error| Failure { error: e, code: 2 };
    let building = match &args.building {
        Some(path) => Building::load(path),
        None => Building::parse(BUILDING, "a_office (built in)"),
    }
    .map_err(|e| bad(e.into()))?;
    if !(args.rate.is_finite() && args.rate > 0.0) {
        return Err(bad(anyhow::anyhow!("--rate must be a positive number")));
    }
    let mut sim = Simulation::new(building, 1);
    sim.aim_for_points(args.points);
    eprintln!("simulating the scan...");
    let setups = sources::from_simulation(&sim.run());
    let temp = tempfile_dir().map_err(Failure::runtime)?;
    let state_dir = args.state_dir.clone().unwrap_or_else(|| temp.clone());
    let runtime = tokio::runtime::Runtime::new().map_err(Failure::runtime)?;
    let result = runtime.block_on(async move {
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
            .await
            .map_err(Failure::runtime)?;
        let scanner_addr = listener.local_addr().map_err(Failure::runtime)?;
        let scanner = FakeScanner::new(
            setups,
            FakeConfig {
                rate: Some(args.rate),
                ..FakeConfig::default()
            },
        );
        tokio::spawn(async move { scanner.serve(listener).await });
        let mut config = Config::default();
        config.scanner.address = format!("tcp://{scanner_addr}");
        config.listen.tcp = args.listen.clone();
        config.listen.http = args.http.clone();
        config.state_dir = Some(state_dir);
        let daemon = Daemon::start(config, Hooks::default())
            .await
            .map_err(Failure::runtime)?;
        println!("fake scanner on {scanner_addr} ({} points/s)", args.rate);
        super::serve::announce(&daemon);
        if let Some(a) = daemon.tcp {
            println!("watch with: fenestra watch {a}");
        }
        let _ = std::io::stdout().flush();
        if args.until_done {
            let mut plans = daemon.plans.clone();
            loop {
                let s = plans.borrow_and_update().clone();
                if s.complete {
                    let p = &s.plan;
                    println!(
                        "scan done: {} points stored, {} stories, {} walls (plan version {})",
                        p.points.total,
                        p.stories.len(),
                        p.walls.len(),
                        s.version
                    );
                    return Ok(());
                }
                tokio::select! {
                    r = plans.changed() => if r.is_err() { return Ok(()) },
                    _ = tokio::time::sleep(Duration::from_secs(1)) => {}
                }
            }
        }
        super::serve::shutdown_signal().await;
        Ok(())
    });
    if args.state_dir.is_none() {
        let _ = std::fs::remove_dir_all(&temp);
    }
    result
}

/// A fresh directory under the system's temporary one.
fn tempfile_dir() -> std::io::Result<PathBuf> {
    let dir = std::env::temp_dir().join(format!("fenestra-demo-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    Ok(dir)
}
