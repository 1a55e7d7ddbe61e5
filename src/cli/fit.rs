//! `fenestra fit SCAN... [-o OUT] [--method paper|default]`: per-story floor
//! plans from point clouds (several files are several setups meeting in
//! the project frame).

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use fenestra::cloud::Scan;
use fenestra::fit::{self, FitInput, Method};
use fenestra::io::{self, Format};

use super::{Failure, Global, read_with_progress};

#[derive(Args)]
pub struct FitArgs {
    #[arg(required = true)]
    scans: Vec<PathBuf>,
    /// The plan; its extension picks the format (.json). JSON on stdout without it.
    #[arg(short, long)]
    out: Option<PathBuf>,
    #[arg(long, value_enum, default_value_t = Method::Default)]
    method: Method,
    /// Read the scans as this format whatever their extension says.
    #[arg(long, value_enum)]
    format: Option<Format>,
}

pub fn run(global: &Global, args: FitArgs) -> Result<(), Failure> {
    let mut input = FitInput::default();
    for path in &args.scans {
        let mut reader = io::open(path, args.format)?;
        let mut scan = Scan::default();
        read_with_progress(global, path, reader.as_mut(), |b| scan.push(b))?;
        input.push_scan(&scan);
    }
    let started = std::time::Instant::now();
    let plan = fit::fit(&input, args.method);
    tracing::info!(
        "{} points: {} stories, {} walls in {:.2} s",
        input.points.len(),
        plan.stories.len(),
        plan.walls.len(),
        started.elapsed().as_secs_f64()
    );
    let json = serde_json::to_string_pretty(&plan).map_err(Failure::runtime)?;
    match &args.out {
        None => println!("{json}"),
        Some(path) => std::fs::write(path, json + "\n")
            .with_context(|| format!("writing {}", path.display()))
            .map_err(Failure::runtime)?,
    }
    Ok(())
}
