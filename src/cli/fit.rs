//! `fenestra fit SCAN... [-o OUT] [--method paper|default]`: per-story floor
//! plans from point clouds (several files are several setups meeting in
//! the project frame).

use std::path::{Path, PathBuf};

use clap::Args;
use fenestra::export::{self, ExportError};
use fenestra::fit::scan_order::ORIGIN_AGREES;
use fenestra::fit::{self, FitInput, Method, PositionFrom};
use fenestra::io::{self, Format};

use super::{Failure, Global, read_with_progress};

#[derive(Args)]
pub struct FitArgs {
    #[arg(required = true)]
    scans: Vec<PathBuf>,
    /// The plan; its extension picks the format: .json, .png (the paper's
    /// bitmap, one per story), .svg (one per story), .geojson, .dxf. JSON
    /// on stdout without it.
    #[arg(short, long)]
    out: Option<PathBuf>,
    /// Only this story, for the per-story formats.
    #[arg(long)]
    story: Option<usize>,
    #[arg(long, value_enum, default_value_t = Method::Default)]
    method: Method,
    /// Read the scans as this format whatever their extension says.
    #[arg(long, value_enum)]
    format: Option<Format>,
    /// Where the scanner stood, for files whose format carries no setups
    /// (PLY, PCD, LAS, XYZ...): "x,y,z" in the project frame.
    #[arg(long, value_parser = parse_xyz)]
    scanner: Option<[f64; 3]>,
}

pub fn parse_xyz(s: &str) -> Result<[f64; 3], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| e.to_string())?;
    match v.as_slice() {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok([*x, *y, *z]),
        _ => Err(format!("expected x,y,z, found {s:?}")),
    }
}

/// The points of `scans` with their setups, for fitting, and how each
/// setup's position is known. Files without setups stand at `scanner`,
/// else where the points tell (with a warning).
pub fn read_input(
    global: &Global,
    scans: &[PathBuf],
    format: Option<Format>,
    scanner: Option<[f64; 3]>,
) -> Result<(FitInput, Vec<PositionFrom>), Failure> {
    let mut input = FitInput::default();
    let mut known = Vec::new();
    for path in scans {
        let format = io::resolve_format(path, format)?;
        let mut reader = io::open(path, Some(format))?;
        // Straight into the fit's arrays, batch by batch: a whole scan of
        // points as read is never held beside them.
        let first = input.setups.len();
        let start = input.points.len();
        let mut index_of: Vec<(u32, u32)> = Vec::new();
        let mut placed = false;
        read_with_progress(global, path, reader.as_mut(), |b| {
            let k = match index_of.iter().find(|(id, _)| *id == b.setup.id) {
                Some(&(_, k)) => k,
                None => {
                    let k = input.setups.len() as u32;
                    let t = b.setup.pose.translation;
                    input.setups.push([t.x, t.y, t.z]);
                    placed |= !b.setup.pose.is_identity();
                    index_of.push((b.setup.id, k));
                    k
                }
            };
            input.points.extend(b.points.iter().map(|p| p.xyz()));
            input
                .setup_of
                .extend(std::iter::repeat_n(k, b.points.len()));
        })?;
        // Fitting reasons about beams: it needs to know where they came from.
        let from = if placed {
            PositionFrom::Recorded
        } else if format.carries_setups() {
            at_origin_unless_told(&mut input, first, start, path, format)
        } else if let Some(p) = scanner {
            input.setups[first..].fill(p);
            PositionFrom::Given
        } else {
            estimate_setups(&mut input, first, start, path, format)
        };
        known.resize(input.setups.len(), from);
    }
    Ok((input, known))
}

/// The setups of the points from `start` on, told by their order
/// ([`fit::scan_order`]); `None` where the order tells none.
fn told(input: &FitInput, start: usize) -> Option<Vec<fit::scan_order::OrderedSetup>> {
    let started = std::time::Instant::now();
    let found = fit::scan_order::setups(&input.points[start..]);
    tracing::debug!(
        "setups told by order: {:.3} s",
        started.elapsed().as_secs_f64()
    );
    found
}

/// The setups `found` (told from the points from `start` on) in place of
/// those from `first` on, each point's setup among them; and a warning
/// of where they stood, `file` saying what it recorded.
fn take_told(
    input: &mut FitInput,
    first: usize,
    start: usize,
    found: &[fit::scan_order::OrderedSetup],
    file: String,
) {
    for (k, s) in found.iter().enumerate() {
        input.setup_of[start + s.points.start..start + s.points.end].fill((first + k) as u32);
    }
    input.setups.truncate(first);
    input.setups.extend(found.iter().map(|s| s.at));
    let at: Vec<String> = found
        .iter()
        .map(|s| format!("({:.2}, {:.2}, {:.2})", s.at[0], s.at[1], s.at[2]))
        .collect();
    tracing::warn!(
        "{file}; told by the order of its points: {} setup(s) at {} (pass --scanner x,y,z to set \
         one for all)",
        found.len(),
        at.join(", ")
    );
}

/// A file of setups that all stand at the origin (every pose the
/// identity) stood there, unless the order of its points tells setups
/// away from it: a PTX or E57 exported with each setup's transform
/// applied to its points (Cyclone's "transformed" export), the matrices
/// left the identity.
fn at_origin_unless_told(
    input: &mut FitInput,
    first: usize,
    start: usize,
    path: &Path,
    format: Format,
) -> PositionFrom {
    match told(input, start) {
        Some(found) if fit::scan_order::away_from_origin(&found) => {
            let file = format!(
                "{}: {} records every setup at the origin, its points placed already",
                path.display(),
                format.name()
            );
            take_told(input, first, start, &found, file);
            PositionFrom::ScanOrder
        }
        _ => PositionFrom::Recorded,
    }
}

/// Where the setups from `first` on stood, read from a file that records
/// none: told by the ground's returns from `start` on, with a warning
/// saying so; at the origin where the ground tells nothing.
fn estimate_setups(
    input: &mut FitInput,
    first: usize,
    start: usize,
    path: &Path,
    format: Format,
) -> PositionFrom {
    if let Some(found) = told(input, start) {
        let file = format!(
            "{}: {} records no scanner position",
            path.display(),
            format.name()
        );
        take_told(input, first, start, &found, file);
        return PositionFrom::ScanOrder;
    }
    match fit::where_scanned::estimated(&input.points[start..]) {
        // An inside scan in its sensor's frame (a PCD's identity viewpoint)
        // stood at the origin: where the ground agrees, it is kept.
        Some(at) if at[0].hypot(at[1]) <= ORIGIN_AGREES => {
            tracing::warn!(
                "{}: {} records no scanner position but the origin, which its ground agrees \
                 with (estimated at ({:.2}, {:.2}, {:.2})); the origin is kept (pass --scanner \
                 x,y,z to set it)",
                path.display(),
                format.name(),
                at[0],
                at[1],
                at[2]
            );
            PositionFrom::Recorded
        }
        Some(at) => {
            tracing::warn!(
                "{}: {} records no scanner position; estimated from the ground's returns at \
                 ({:.2}, {:.2}, {:.2}), one for all its setups (pass --scanner x,y,z to set it)",
                path.display(),
                format.name(),
                at[0],
                at[1],
                at[2]
            );
            input.setups[first..].fill(at);
            PositionFrom::GroundFalloff
        }
        None => {
            tracing::warn!(
                "{}: {} records no scanner position and its ground tells none; assuming the \
                 origin (pass --scanner x,y,z): the side each wall was seen from, its openings \
                 and the rooms follow from where the beams came from, and no wall is taken \
                 through a scanner",
                path.display(),
                format.name()
            );
            PositionFrom::Assumed
        }
    }
}

pub fn run(global: &Global, args: FitArgs) -> Result<(), Failure> {
    let reading = std::time::Instant::now();
    let (input, known) = read_input(global, &args.scans, args.format, args.scanner)?;
    tracing::debug!(
        "read {} points in {:.3} s",
        input.points.len(),
        reading.elapsed().as_secs_f64()
    );
    let started = std::time::Instant::now();
    let points = input.points.len();
    let mut plan = fit::fit_owned(input, args.method);
    for (setup, from) in plan.setups.iter_mut().zip(known) {
        setup.position_from = from;
    }
    tracing::info!(
        "{} points: {} stories, {} walls in {:.2} s",
        points,
        plan.stories.len(),
        plan.walls.len(),
        started.elapsed().as_secs_f64()
    );
    match &args.out {
        None => println!(
            "{}",
            serde_json::to_string_pretty(&plan).map_err(Failure::runtime)?
        ),
        Some(path) => {
            let written = export::write(&plan, path, args.story).map_err(|e| {
                let code = match e {
                    ExportError::UnknownFormat { .. } | ExportError::NoSuchStory(_) => 2,
                    _ => 1,
                };
                Failure {
                    error: e.into(),
                    code,
                }
            })?;
            for p in written {
                tracing::info!("wrote {}", p.display());
            }
        }
    }
    Ok(())
}
