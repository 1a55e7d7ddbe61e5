//! `fenestra bench suggest`: what the suggested next setup is worth. On
//! every building model: scan it from its first setup alone, all round;
//! ask for a suggestion; then scan from the suggestion, from 12 random
//! positions around the building (outside the footprint, 3 to 25 m from
//! it) and from the crew's rule of thumb (the first setup mirrored through
//! the footprint's centre), and count the truth wall faces each adds: at
//! least 50 returns from the second setup, fewer from the first.

use std::path::PathBuf;

use clap::Args;
use fenestra::building::Building;
use fenestra::fit::{self, FitInput, Params as FitParams};
use fenestra::raycast::point_in_polygon;
use fenestra::simulate::{self, Simulation, Truth};
use fenestra::suggest::{self, Params};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;

use crate::cli::Failure;

/// A face counts as seen from a setup with this many returns.
const SEEN: u64 = 50;
const RANDOM: usize = 12;

#[derive(Args)]
pub struct SuggestBenchArgs {
    /// Building models (every .toml in fixtures/buildings by default).
    buildings: Vec<PathBuf>,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Returns of the first setup's scan (the others scan at its steps).
    #[arg(long, default_value_t = 150_000)]
    points: usize,
}

/// One setup's scan of `building` from `at`, all round, at `scale`.
fn scan_from(
    building: &Building,
    at: [f64; 3],
    scale: Option<f64>,
    seed: u64,
    points: usize,
) -> Result<(Simulation, Truth, FitInput), Failure> {
    let placed = building
        .clone()
        .scanned_from(&[[at[0], at[1], at[2], f64::NAN]], Some(360.0))
        .map_err(|e| Failure {
            error: anyhow::anyhow!(e),
            code: 2,
        })?;
    let mut sim = Simulation::new(placed, seed);
    match scale {
        Some(s) => sim.set_step_scale(s),
        None => sim.aim_for_points(points),
    }
    let sweeps = sim.run();
    let truth = Truth::of(&sim, &sweeps);
    let mut input = FitInput::default();
    input.push_scan(&simulate::to_scan(&sweeps));
    Ok((sim, truth, input))
}

/// Faces the second scan sees that the first did not.
fn added(first: &Truth, second: &Truth) -> usize {
    first
        .walls
        .iter()
        .zip(&second.walls)
        .filter(|(a, b)| a.returns < SEEN && b.returns >= SEEN)
        .count()
}

/// Distance from `p` to the footprint's boundary.
fn to_footprint(p: [f64; 2], poly: &[[f64; 2]]) -> f64 {
    (0..poly.len())
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let t = (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (dx * dx + dy * dy).max(1e-12))
                .clamp(0.0, 1.0);
            (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
        })
        .fold(f64::INFINITY, f64::min)
}

/// Random positions outside the footprint, 3 to 25 m from it.
fn random_positions(b: &Building, z: f64, seed: u64) -> Vec<[f64; 3]> {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let (lo, hi) = b.footprint.iter().fold(
        ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]),
        |(lo, hi), v| {
            (
                [lo[0].min(v[0]), lo[1].min(v[1])],
                [hi[0].max(v[0]), hi[1].max(v[1])],
            )
        },
    );
    let mut out = Vec::new();
    for _ in 0..100_000 {
        if out.len() == RANDOM {
            break;
        }
        let p = [
            rng.random_range(lo[0] - 25.0..hi[0] + 25.0),
            rng.random_range(lo[1] - 25.0..hi[1] + 25.0),
        ];
        let d = to_footprint(p, &b.footprint);
        if !point_in_polygon(p, &b.footprint) && (3.0..=25.0).contains(&d) {
            out.push([p[0], p[1], z]);
        }
    }
    out
}

pub fn run(args: SuggestBenchArgs) -> Result<(), Failure> {
    println!(
        "| fixture | suggested | median random | best random | rule of thumb | random at most the suggestion | suggestion s |"
    );
    println!("|---|---|---|---|---|---|---|");
    let mut passed = 0;
    let paths = super::buildings(&args.buildings)?;
    let total = paths.len();
    for (name, b) in paths {
        let Some(first) = b.setups.first().map(|s| s.position) else {
            continue;
        };
        let (sim, truth, input) = scan_from(&b, first, None, args.seed, args.points)?;
        let scale = Some(sim.step_scale());
        let clock = std::time::Instant::now();
        let plan = fit::fit_default(&input, &FitParams::default());
        let found = suggest::suggest(&plan, &input, first, &Params::default());
        let took = clock.elapsed().as_secs_f64();
        let gain = |at: [f64; 3]| -> Result<usize, Failure> {
            let n = added(&truth, &scan_from(&b, at, scale, args.seed, args.points)?.1);
            tracing::info!("{name}: from ({:.1}, {:.1}) {n} faces added", at[0], at[1]);
            Ok(n)
        };
        let suggested = match found.suggestions.first() {
            Some(s) => gain(s.position)?,
            None => 0,
        };
        let [cx, cy] = b.footprint_centre();
        let thumb = gain([2.0 * cx - first[0], 2.0 * cy - first[1], first[2]])?;
        let mut random = random_positions(&b, first[2], args.seed)
            .into_iter()
            .map(gain)
            .collect::<Result<Vec<_>, _>>()?;
        random.sort();
        let at_most = random.iter().filter(|r| **r <= suggested).count();
        let ok = at_most * 4 >= random.len() * 3 && suggested >= thumb;
        passed += usize::from(ok);
        println!(
            "| {name} | {suggested} | {} | {} | {thumb} | {at_most} of {}{} | {took:.2} |",
            random[random.len() / 2],
            random.last().copied().unwrap_or(0),
            random.len(),
            if ok { "" } else { " (short)" }
        );
    }
    println!(
        "\n{passed} of {} buildings: the suggestion adds at least as many faces as 75 % of random positions and as the rule of thumb",
        total
    );
    Ok(())
}
