//! `fenestra suggest SCAN...`: where to put the tripod next (src/suggest),
//! as JSON, best first.

use std::path::PathBuf;

use clap::Args;
use fenestra::fit::{self, Params as FitParams};
use fenestra::io::Format;
use fenestra::suggest::{self, Params};

use super::fit::{parse_xyz, read_input};
use super::{Failure, Global};

#[derive(Args)]
pub struct SuggestArgs {
    /// The setups scanned so far, in any readable format.
    #[arg(required = true)]
    scans: Vec<PathBuf>,
    /// Where the scanner stands now, "x,y,z" (default: the last setup's
    /// position; for files without setups, where they were scanned from).
    #[arg(long, value_parser = parse_xyz)]
    scanner: Option<[f64; 3]>,
    /// Suggestions wanted.
    #[arg(long, default_value_t = 3)]
    count: usize,
    /// The scanner's horizontal field of view, degrees.
    #[arg(long, default_value_t = 360.0)]
    fov: f64,
    /// Write the JSON here instead of stdout.
    #[arg(short, long)]
    out: Option<PathBuf>,
    /// Read the scans as this format whatever their extension says.
    #[arg(long, value_enum)]
    format: Option<Format>,
}

pub fn run(global: &Global, args: SuggestArgs) -> Result<(), Failure> {
    let bad = |m: String| Failure {
        error: anyhow::anyhow!(m),
        code: 2,
    };
    if !(args.fov > 0.0 && args.fov <= 360.0) {
        return Err(bad(format!(
            "--fov: from 0 to 360 degrees, not {}",
            args.fov
        )));
    }
    if !(1..=100).contains(&args.count) {
        return Err(bad(format!("--count: from 1 to 100, not {}", args.count)));
    }
    let (input, _) = read_input(global, &args.scans, args.format, args.scanner)?;
    let Some(scanner) = args.scanner.or_else(|| input.setups.last().copied()) else {
        return Err(bad("no setup in the scans and no --scanner".into()));
    };
    let started = std::time::Instant::now();
    let plan = fit::fit_default(&input, &FitParams::default());
    let fitted = started.elapsed();
    let params = Params {
        count: args.count,
        fov_deg: args.fov,
        ..Params::default()
    };
    let found = suggest::suggest(&plan, &input, scanner, &params);
    tracing::info!(
        "{} points: fitted in {:.2} s, {} suggestions in {:.2} s",
        input.points.len(),
        fitted.as_secs_f64(),
        found.suggestions.len(),
        (started.elapsed() - fitted).as_secs_f64()
    );
    let json = serde_json::to_string_pretty(&found).map_err(Failure::runtime)?;
    match &args.out {
        Some(path) => std::fs::write(path, json + "\n")
            .map_err(|e| Failure::runtime(anyhow::anyhow!("{}: {e}", path.display())))?,
        None => println!("{json}"),
    }
    Ok(())
}
