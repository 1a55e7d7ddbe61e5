//! `fenestra info FILE...`: format, setups and poses, points read and
//! skipped, bounding box and intensity range, as text or one JSON object
//! per file.

use std::path::{Path, PathBuf};

use clap::Args;
use fenestra::cloud::Summary;
use fenestra::io::{self, FileError, Format};

use super::{Failure, Global, read_with_progress};

#[derive(Args)]
pub struct InfoArgs {
    /// Point-cloud files.
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Read as this format whatever the extension says.
    #[arg(long, value_enum)]
    format: Option<Format>,
    /// One JSON object per file on its own line.
    #[arg(long)]
    json: bool,
}

#[derive(serde::Serialize)]
struct FileInfo<'a> {
    path: &'a Path,
    format: Format,
    #[serde(flatten)]
    summary: Summary,
}

fn describe(
    global: &Global,
    path: &Path,
    format: Option<Format>,
) -> Result<(Format, Summary), FileError> {
    let format = io::resolve_format(path, format)?;
    let mut reader = io::open(path, Some(format))?;
    let mut summary = Summary::default();
    read_with_progress(global, path, reader.as_mut(), |batch| summary.add(&batch))?;
    summary.finish(&reader.setups(), reader.skipped());
    Ok((format, summary))
}

pub fn run(global: &Global, args: InfoArgs) -> Result<(), Failure> {
    let mut first_failure = None;
    let mut failed = 0;
    for path in &args.files {
        match describe(global, path, args.format) {
            Ok((format, summary)) => {
                if args.json {
                    let info = FileInfo {
                        path,
                        format,
                        summary,
                    };
                    let line = serde_json::to_string(&info).map_err(Failure::runtime)?;
                    println!("{line}");
                } else {
                    print!("{}", render(path, format, &summary));
                }
            }
            // Later files are still described; the exit code reports the failure.
            Err(e) if args.files.len() > 1 => {
                let failure = Failure::from(e);
                eprintln!("fenestra: {:#}", failure.error);
                first_failure.get_or_insert(failure.code);
                failed += 1;
            }
            Err(e) => return Err(e.into()),
        }
    }
    match first_failure {
        None => Ok(()),
        Some(code) => Err(Failure {
            error: anyhow::anyhow!("{failed} of {} files could not be read", args.files.len()),
            code,
        }),
    }
}

fn render(path: &Path, format: Format, s: &Summary) -> String {
    use std::fmt::Write;
    let mut o = String::new();
    let _ = writeln!(o, "{}", path.display());
    let _ = writeln!(o, "  format     {}", format.name());
    let _ = writeln!(o, "  points     {}", s.points);
    let _ = writeln!(
        o,
        "  skipped    {} missing, {} invalid, {} non-finite",
        s.skipped.missing, s.skipped.invalid, s.skipped.non_finite
    );
    match &s.bbox {
        Some(b) => {
            let size = b.size();
            for (axis, i) in [("x", 0), ("y", 1), ("z", 2)] {
                let _ = writeln!(
                    o,
                    "  {axis}          {:.3} .. {:.3}  ({:.3} m)",
                    b.min[i], b.max[i], size[i]
                );
            }
        }
        None => {
            let _ = writeln!(o, "  extent     (no points)");
        }
    }
    match &s.intensity {
        Some(r) => {
            let _ = writeln!(o, "  intensity  {:.4} .. {:.4}", r.min, r.max);
        }
        None => {
            let _ = writeln!(o, "  intensity  none");
        }
    }
    let _ = writeln!(o, "  setups     {}", s.setups.len());
    for setup in &s.setups {
        let [x, y, z] = setup.translation;
        let name = setup
            .name
            .as_deref()
            .map(|n| format!(" {n:?}"))
            .unwrap_or_default();
        let _ = writeln!(
            o,
            "    {}{name}: {} points, at ({x:.3}, {y:.3}, {z:.3}), heading {:.3}°",
            setup.id, setup.points, setup.heading_deg
        );
        let [w, qx, qy, qz] = setup.quaternion;
        let _ = writeln!(o, "      quaternion w {w:.6} x {qx:.6} y {qy:.6} z {qz:.6}");
        if let Some([sx, sy, sz]) = setup.scale {
            let _ = writeln!(
                o,
                "      scale {sx:.6} {sy:.6} {sz:.6} (the file's matrix is not rigid: points placed by it as it stands)"
            );
        }
    }
    o
}
