//! `fenestra export STATE_DIR OUT`: the session's stored points, from the
//! journal, as any writable format (E57 and PTX keep the setups' poses).

use std::path::PathBuf;

use clap::Args;
use fenestra::cloud::Scan;
use fenestra::daemon::journal;
use fenestra::io::{self, Format};

use super::{Failure, Global};

#[derive(Args)]
pub struct ExportArgs {
    state_dir: PathBuf,
    out: PathBuf,
    /// The format, when the extension does not say.
    #[arg(long, value_enum)]
    format: Option<Format>,
}

pub fn run(global: &Global, args: ExportArgs) -> Result<(), Failure> {
    let recovered = journal::read_dir(&args.state_dir).map_err(|e| Failure {
        error: e.into(),
        code: 2,
    })?;
    if let Some((offset, len)) = recovered.truncated {
        eprintln!(
            "fenestra: {}: damaged tail of {len} bytes at byte {offset} left out",
            args.state_dir.join(journal::FILE_NAME).display()
        );
    }
    // Each setup's batches together, setups in the order they came.
    let mut scan = Scan::default();
    for b in recovered.batches {
        scan.push(b);
    }
    io::write_scan(&args.out, args.format, &scan)?;
    if !global.quiet {
        eprintln!(
            "{}: {} points, {} setups",
            args.out.display(),
            scan.point_count(),
            scan.setups.len()
        );
    }
    Ok(())
}
