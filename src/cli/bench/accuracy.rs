//! `fenestra bench accuracy`: every building model simulated clean and
//! with scanner realism (turned by a non-integer angle), fitted and scored
//! against its truth: the README's accuracy table.

use std::path::PathBuf;

use clap::Args;
use fenestra::building::Building;
use fenestra::fit::{self, FloorSource, Method};
use fenestra::score::fixture::{realistic, small_scan};
use fenestra::score::thickness::ThicknessScore;
use fenestra::score::{Score, score};

use crate::cli::Failure;

#[derive(Args)]
pub struct AccuracyArgs {
    /// Building models (every .toml in fixtures/buildings by default).
    buildings: Vec<PathBuf>,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Degrees the realistic scans are turned by.
    #[arg(long, default_value_t = 13.7, allow_negative_numbers = true)]
    rotate: f64,
    #[arg(long, value_enum, default_value_t = Method::Default)]
    method: Method,
    /// Instead of the models, this many generated buildings (`fenestra
    /// generate`), seeds from `--first` on: buildings never tuned to.
    #[arg(long)]
    generated: Option<u64>,
    #[arg(long, default_value_t = 1)]
    first: u64,
}

/// A maximum error, and in brackets the maximum over what the plan says
/// it saw.
fn max_cm(all: Option<f64>, seen: Option<f64>) -> String {
    match (all, seen) {
        (Some(a), Some(s)) => format!("{a:.1} ({s:.1})"),
        (Some(a), None) => format!("{a:.1} (-)"),
        (None, _) => "-".into(),
    }
}

/// Simulates `building` at its small variant and scores `method` on it.
fn run_one(building: Building, seed: u64, method: Method) -> Score {
    let (input, truth) = small_scan(building, seed);
    score(&fit::fit(&input, method), &truth)
}

fn floors(s: &Score) -> String {
    s.floors
        .iter()
        .map(|f| match (f.source, f.range, f.error) {
            (Some(FloorSource::Seen), _, Some(e)) => format!("seen {:+.1} cm", e * 100.0),
            (Some(FloorSource::Inferred), Some(r), _) => format!(
                "inferred {:.2} m {}",
                r[1] - r[0],
                if f.in_range { "holds" } else { "MISSES" }
            ),
            _ => "-".into(),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

fn row(name: &str, scan: &str, s: &Score) -> String {
    let o = &s.overall;
    let op = &s.openings;
    let kinds = |a: usize, b: usize| {
        if b == 0 {
            "-".into()
        } else {
            format!("{a}/{b}")
        }
    };
    format!(
        "| {name} | {scan} | {}/{} | {:.2} | {:.2} | {} | {} | {} | {} | {:.2} | {:.2} | {} | {} |",
        s.plan_stories,
        s.truth_stories,
        o.recall,
        o.precision,
        o.fragmentation.map_or("-".into(), |f| format!("{f:.2}")),
        floors(s),
        kinds(op.windows_as_window, op.windows_matched),
        kinds(op.doors_as_door, op.doors_matched),
        op.recall,
        op.facade_precision,
        max_cm(op.max_sill_cm, op.max_seen_sill_cm),
        max_cm(op.max_head_cm, op.max_seen_head_cm),
    )
}

/// `e` to a tenth, or "-".
fn tenths(e: Option<f64>) -> String {
    e.map_or("-".into(), |e| format!("{e:.1}"))
}

/// Rooms against the truth's (protocol/score.md, "Rooms"), and the
/// walls' thickness ("Thickness").
fn room_row(name: &str, scan: &str, s: &Score) -> String {
    let (r, t) = (&s.rooms, &s.thickness);
    format!(
        "| {name} | {scan} | {} | {} | {:.2} | {:.2} | {} | {}/{} | {} | {} |",
        r.truth_seen,
        r.detected,
        r.recall,
        r.precision,
        r.median_area_error
            .map_or("-".into(), |e| format!("{:.1} %", e * 100.0)),
        t.measured,
        t.walls,
        tenths(t.median_error_cm),
        tenths(t.max_error_cm),
    )
}

pub fn run(args: AccuracyArgs) -> Result<(), Failure> {
    let paths = match args.generated {
        Some(n) => (args.first..args.first + n)
            .map(|seed| (format!("generated {seed}"), Building::generated(seed)))
            .collect(),
        None => super::buildings(&args.buildings)?,
    };
    println!(
        "| fixture | scan | stories | recall | precision | walls per face | floors | windows as window | doors as door | opening recall | facade opening precision | max sill cm (seen) | max head cm (seen) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let (mut recalled, mut counted, mut precise, mut detected) = (0.0, 0.0, 0.0, 0.0);
    let mut rooms = Vec::new();
    let mut thickness = ThicknessScore::default();
    let mut medians = Vec::new();
    for (name, building) in paths {
        let turned = realistic(building.clone(), args.rotate);
        for (scan, b) in [("clean", building), ("realism", turned)] {
            let s = run_one(b, args.seed, args.method);
            let o = &s.overall;
            recalled += o.recall * o.truth_walls as f64;
            counted += o.truth_walls as f64;
            precise += o.precision * o.detected_walls as f64;
            detected += o.detected_walls as f64;
            println!("{}", row(&name, scan, &s));
            rooms.push(room_row(&name, scan, &s));
            let t = &s.thickness;
            thickness.walls += t.walls;
            thickness.measured += t.measured;
            medians.extend(t.median_error_cm);
            thickness.max_error_cm = [thickness.max_error_cm, t.max_error_cm]
                .into_iter()
                .flatten()
                .reduce(f64::max);
        }
    }
    println!(
        "\n| fixture | scan | rooms seen | plan rooms | room recall | room precision | median area error | walls with thickness measured | thickness error cm (median) | (max) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for r in rooms {
        println!("{r}");
    }
    println!(
        "\npooled: recall {:.3} over {counted} faces, precision {:.3} over {detected} walls",
        recalled / counted.max(1.0),
        precise / detected.max(1.0)
    );
    medians.sort_by(f64::total_cmp);
    println!(
        "thickness: measured on {} of {} walls, error median of the scans' medians {} cm, max {} cm",
        thickness.measured,
        thickness.walls,
        tenths(medians.get(medians.len().saturating_sub(1) / 2).copied()),
        tenths(thickness.max_error_cm),
    );
    Ok(())
}
