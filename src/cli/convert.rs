//! `fenestra convert IN OUT`: any readable format to any writable one,
//! keeping setups and poses where the target carries them (PTX, E57) and
//! project-frame points otherwise.

use std::path::PathBuf;

use clap::Args;
use fenestra::cloud::Scan;
use fenestra::io::{self, Format};

use super::{Failure, Global, read_with_progress};

#[derive(Args)]
pub struct ConvertArgs {
    input: PathBuf,
    output: PathBuf,
    /// Read the input as this format whatever its extension says.
    #[arg(long, value_enum)]
    format: Option<Format>,
    /// Write this format whatever the output's extension says (also picks
    /// ply-ascii, pcd-ascii, pcd-compressed).
    #[arg(long, value_enum)]
    to: Option<Format>,
}

pub fn run(global: &Global, args: ConvertArgs) -> Result<(), Failure> {
    let to = io::resolve_format(&args.output, args.to)?;
    let mut reader = io::open(&args.input, args.format)?;
    let mut scan = Scan::default();
    read_with_progress(global, &args.input, reader.as_mut(), |b| scan.push(b))?;
    let skipped = reader.skipped();
    if skipped.non_finite > 0 {
        tracing::warn!(
            "{}: skipped {} points with non-finite coordinates",
            args.input.display(),
            skipped.non_finite
        );
    }
    if scan.setups.len() > 1 && !to.carries_setups() {
        tracing::info!(
            "{} setups merged: {} keeps project-frame points without poses",
            scan.setups.len(),
            to.name()
        );
    }
    io::write_scan(&args.output, Some(to), &scan)?;
    if !global.quiet {
        println!(
            "{} -> {}: {} points in {} setups ({} skipped)",
            args.input.display(),
            args.output.display(),
            scan.point_count(),
            scan.setups.len(),
            skipped.total()
        );
    }
    Ok(())
}
