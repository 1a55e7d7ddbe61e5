//! Subcommands of the `fenestra` binary, one file each, and what they
//! share: global flags, logging, progress bars and exit codes.

mod bench;
mod convert;
mod demo;
mod export;
mod fake_scanner;
mod fit;
mod generate;
mod info;
mod progress;
mod score;
mod serve;
mod simulate;
mod suggest;
mod watch;

use clap::{Args, Parser, Subcommand};
use fenestra::daemon::config::LogFormat;

pub use progress::read_with_progress;

#[derive(Parser)]
#[command(
    name = "fenestra",
    version,
    about = "Floor plans from exterior laser scans"
)]
pub struct Cli {
    #[command(flatten)]
    pub global: Global,
    #[command(subcommand)]
    command: Command,
}

#[derive(Args, Clone)]
pub struct Global {
    /// Only errors on stderr; no progress bars.
    #[arg(short, long, global = true)]
    pub quiet: bool,
    /// More log output (-v info, -vv debug, -vvv trace).
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    pub verbose: u8,
}

#[derive(Subcommand)]
enum Command {
    /// Describe point-cloud files: format, setups and poses, counts, extent.
    Info(info::InfoArgs),
    /// Convert a point-cloud file to another format.
    Convert(convert::ConvertArgs),
    /// A simulated scanner on TCP (protocol/scanner.md), for tests and demos.
    FakeScanner(fake_scanner::FakeScannerArgs),
    /// Fit stories and walls: per-story floor plans.
    Fit(fit::FitArgs),
    /// Score a plan against a simulator's ground truth.
    Score(score::ScoreArgs),
    /// Simulate an exterior scan of a building model, with ground truth.
    Simulate(simulate::SimulateArgs),
    /// A building model drawn at random from a seed (TOML).
    Generate(generate::GenerateArgs),
    /// Where to put the tripod next: suggested setups, best first (JSON).
    Suggest(suggest::SuggestArgs),
    /// The live daemon: scanner link, incremental fitting, clients.
    Serve(serve::ServeArgs),
    /// The terminal client of a running daemon.
    Watch(watch::WatchArgs),
    /// A daemon session's stored points, from its journal, as a file.
    Export(export::ExportArgs),
    /// A fake scanner and a daemon on this machine: the product at work.
    Demo(demo::DemoArgs),
    /// Measure throughput in release mode.
    #[command(subcommand)]
    Bench(bench::BenchCommand),
}

/// An error with the exit code it maps to.
pub struct Failure {
    pub error: anyhow::Error,
    pub code: u8,
}

impl Failure {
    pub fn runtime(error: impl Into<anyhow::Error>) -> Failure {
        Failure {
            error: error.into(),
            code: 1,
        }
    }
}

impl From<fenestra::io::FileError> for Failure {
    fn from(e: fenestra::io::FileError) -> Failure {
        let code = if e.is_bad_input() { 2 } else { 1 };
        Failure {
            error: e.into(),
            code,
        }
    }
}

pub fn run(cli: Cli) -> Result<(), Failure> {
    // The daemon's commands pick their own log format and level.
    match cli.command {
        Command::Serve(args) => return serve::run(&cli.global, args),
        Command::Demo(args) => return demo::run(&cli.global, args),
        _ => init_logging(&cli.global, LogFormat::Text, "warn"),
    }
    match cli.command {
        Command::Serve(_) | Command::Demo(_) => Ok(()),
        Command::Watch(args) => watch::run(&cli.global, args),
        Command::Export(args) => export::run(&cli.global, args),
        Command::Info(args) => info::run(&cli.global, args),
        Command::Convert(args) => convert::run(&cli.global, args),
        Command::Fit(args) => fit::run(&cli.global, args),
        Command::FakeScanner(args) => fake_scanner::run(&cli.global, args),
        Command::Score(args) => score::run(&cli.global, args),
        Command::Simulate(args) => simulate::run(&cli.global, args),
        Command::Suggest(args) => suggest::run(&cli.global, args),
        Command::Generate(args) => generate::run(args),
        Command::Bench(cmd) => bench::run(&cli.global, cmd),
    }
}

/// Logs on stderr: `default` is the level without -q or -v. Colours only
/// on a terminal: a file or the systemd journal gets plain text.
pub fn init_logging(global: &Global, format: LogFormat, default: &str) {
    use std::io::IsTerminal;
    use tracing_subscriber::EnvFilter;
    let level = match (global.quiet, global.verbose) {
        (true, _) => "error",
        (false, 0) => default,
        (false, 1) => "info",
        (false, 2) => "debug",
        _ => "trace",
    };
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new(level));
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .with_target(false);
    match format {
        LogFormat::Json => builder.json().init(),
        LogFormat::Text => builder.init(),
    }
}
