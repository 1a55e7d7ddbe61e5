//! `fenestra simulate BUILDING.toml --out SCAN`: a simulated exterior scan,
//! its ground truth and a top-down preview.

use std::io::{BufWriter, Write};
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use fenestra::building::{Building, Realism};
use fenestra::io::{self, Format};
use fenestra::simulate::{self, Simulation, Truth};

use super::{Failure, Global};

#[derive(Args)]
pub struct SimulateArgs {
    /// Building model (TOML, see protocol/building.md).
    building: PathBuf,
    /// The scan; its extension picks the format (PTX keeps the full grid).
    #[arg(long, short)]
    out: PathBuf,
    /// Ground truth JSON (protocol/truth.md).
    #[arg(long)]
    truth: Option<PathBuf>,
    /// Top-down PNG of points by surface class with the true walls.
    #[arg(long)]
    preview: Option<PathBuf>,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// About this many returns in all (the angular steps are scaled).
    #[arg(long, conflicts_with = "variant")]
    points: Option<usize>,
    /// A point count named in the building's [variants] (small, full).
    #[arg(long)]
    variant: Option<String>,
    /// Scan as in the field: noise by range and incidence, mixed pixels,
    /// glass returns and ghosts, bowed and leaning walls, registration
    /// error (the building's [realism] if it has one, else the field preset).
    #[arg(long)]
    realism: bool,
    /// Turn the building and its setups by this many degrees about z.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    rotate: f64,
    /// Scan from here instead of the building's setups: "x,y,z[,heading]"
    /// (heading in degrees counter-clockwise from +x; without it, facing
    /// the footprint's centre). Repeatable; each takes the building's
    /// first setup's scanner otherwise.
    #[arg(long = "setup", value_parser = parse_setup, allow_hyphen_values = true)]
    setups: Vec<[f64; 4]>,
    /// Horizontal field of view of every setup, degrees, centred on its
    /// heading (360: all round).
    #[arg(long)]
    fov: Option<f64>,
    /// Write this format whatever the extension says.
    #[arg(long, value_enum)]
    format: Option<Format>,
}

pub fn run(global: &Global, args: SimulateArgs) -> Result<(), Failure> {
    let (building, target) = scanned_building(&args)?;
    let format = io::resolve_format(&args.out, args.format)?;
    let mut sim = Simulation::new(building, args.seed);
    if let Some(n) = target {
        sim.aim_for_points(n);
    }
    let started = std::time::Instant::now();
    let sweeps = sim.run();
    let rays: usize = sweeps.iter().map(|s| s.cells.len()).sum();
    tracing::info!("{rays} rays in {:.2} s", started.elapsed().as_secs_f64());

    if format == Format::Ptx {
        write_ptx(&args.out, &sweeps)?;
    } else {
        io::write_scan(&args.out, Some(format), &simulate::to_scan(&sweeps))?;
    }
    let truth = Truth::of(&sim, &sweeps);
    if let Some(path) = &args.truth {
        let json = serde_json::to_string_pretty(&truth).map_err(Failure::runtime)?;
        std::fs::write(path, json + "\n")
            .with_context(|| format!("writing {}", path.display()))
            .map_err(Failure::runtime)?;
    }
    if let Some(path) = &args.preview {
        simulate::write_preview(&sim, &sweeps, path)
            .with_context(|| format!("writing {}", path.display()))
            .map_err(Failure::runtime)?;
    }
    if !global.quiet {
        let seen = truth.walls.iter().filter(|w| w.seen).count();
        println!(
            "{}: {} points from {} setups ({} rays), {} of {} wall faces seen -> {}",
            truth.building,
            truth.points,
            truth.setups.len(),
            rays,
            seen,
            truth.walls.len(),
            args.out.display()
        );
    }
    Ok(())
}

/// The building model of `args`, turned, scanned from its setups, with
/// its realism, and the points its variant aims for.
fn scanned_building(args: &SimulateArgs) -> Result<(Building, Option<usize>), Failure> {
    let building = Building::load(&args.building).map_err(|e| Failure {
        error: e.into(),
        code: 2,
    })?;
    let target = match (&args.variant, args.points) {
        (Some(v), _) => Some(*building.variants.get(v).ok_or_else(|| Failure {
            error: anyhow::anyhow!(
                "{}: no variant {v:?} (has: {})",
                args.building.display(),
                building.variants.keys().cloned().collect::<Vec<_>>().join(", ")
            ),
            code: 2,
        })?),
        (None, p) => p,
    };
    let mut building = building
        .rotated(args.rotate)
        .scanned_from(&args.setups, args.fov)
        .map_err(|e| Failure {
            error: anyhow::anyhow!("{}: {e}", args.building.display()),
            code: 2,
        })?;
    if args.realism {
        let r = building.realism.unwrap_or_else(Realism::field);
        building = building.with_realism(r);
    } else if let Some(r) = building.realism {
        building = building.with_realism(r);
    }
    Ok((building, target))
}

/// The sweeps as a PTX file: one gridded block per setup, at its
/// recorded pose.
fn write_ptx(out: &std::path::Path, sweeps: &[simulate::SetupSweep]) -> Result<(), Failure> {
    let origin = io::Origin::new(out.display().to_string());
    let file = std::fs::File::create(out).map_err(|e| origin.io(e))?;
    let mut w = BufWriter::with_capacity(1 << 20, file);
    for s in sweeps {
        let cells = s.cells.iter().map(|c| c.map(|r| (r.local, r.intensity)));
        io::ptx::write_grid(
            &mut w,
            &s.setup.recorded_pose,
            s.setup.columns,
            s.setup.rows,
            cells,
        )
        .map_err(|e| origin.io(e))?;
    }
    w.flush().map_err(|e| origin.io(e))?;
    Ok(())
}

/// "x,y,z" or "x,y,z,heading".
fn parse_setup(s: &str) -> Result<[f64; 4], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("{s:?}: {e}"))?;
    match v[..] {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok([x, y, z, f64::NAN]),
        [x, y, z, h] if v.iter().all(|c| c.is_finite()) => Ok([x, y, z, h]),
        _ => Err(format!("expected x,y,z or x,y,z,heading, found {s:?}")),
    }
}
