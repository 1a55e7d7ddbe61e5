//! `fenestra score PLAN TRUTH`: a plan against a simulator's ground truth.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use fenestra::fit::{FloorSource, Plan};
use fenestra::score::{Score, StoryScore, score};
use fenestra::simulate::Truth;

use super::{Failure, Global};

#[derive(Args)]
pub struct ScoreArgs {
    plan: PathBuf,
    truth: PathBuf,
    /// The score as JSON.
    #[arg(long)]
    json: bool,
}

fn load<T: serde::de::DeserializeOwned>(path: &PathBuf) -> Result<T, Failure> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading {}", path.display()))
        .map_err(|e| Failure { error: e, code: 2 })?;
    serde_json::from_str(&text).map_err(|e| Failure {
        error: anyhow::anyhow!("{}: line {}: {e}", path.display(), e.line()),
        code: 2,
    })
}

fn opt(v: Option<f64>, digits: usize) -> String {
    // Adding zero turns -0.0 into 0.0.
    v.map_or("-".into(), |v| format!("{:.digits$}", v + 0.0))
}

fn row(name: &str, s: &StoryScore) -> String {
    format!(
        "{name:<8} {:>7} {:>6} {:>6} {:>6.3} {:>6.3} {:>8} {:>8} {:>8} {:>8} {:>6.3} {:>6.3} {:>6}",
        opt(s.ceiling_error.map(|e| e * 100.0), 1),
        s.truth_walls,
        s.detected_walls,
        s.recall,
        s.precision,
        opt(s.median_offset_cm, 2),
        opt(s.p90_offset_cm, 2),
        opt(s.median_angle_deg, 3),
        opt(s.p90_angle_deg, 3),
        s.coverage,
        s.iou,
        opt(s.fragmentation, 2)
    )
}

pub fn render(s: &Score) -> String {
    let mut out = format!(
        "stories: truth {}, plan {}; points explained {:.1}%\n",
        s.truth_stories,
        s.plan_stories,
        s.explained * 100.0
    );
    out += "story    ceil cm  truth detect recall  prec.  off cm  p90 cm   ang deg  p90 deg  cover    IoU  frag.\n";
    for st in &s.stories {
        out += &row(&st.story.to_string(), st);
        out += "\n";
    }
    out += &row("all", &s.overall);
    out += "\n";
    for st in &s.stories {
        for (f, returns) in &st.missed {
            out += &format!(
                "story {}: missed face ({:.2}, {:.2}) to ({:.2}, {:.2}), {returns} returns\n",
                st.story, f[0], f[1], f[2], f[3]
            );
        }
        if !st.extra.is_empty() {
            out += &format!(
                "story {}: walls matching no face: {:?}\n",
                st.story, st.extra
            );
        }
    }
    for f in &s.floors {
        out += &format!(
            "floor {}: truth {:.2} m, plan {} {}, error {} cm, range {} ({})\n",
            f.story,
            f.truth_z,
            opt(f.plan_z, 2),
            f.source.map_or("-", |s| match s {
                FloorSource::Seen => "seen",
                FloorSource::Inferred => "inferred",
            }),
            opt(f.error.map(|e| e * 100.0), 1),
            f.range
                .map_or("-".into(), |r| format!("{:.2} to {:.2} m", r[0], r[1])),
            if f.in_range {
                "holds the truth"
            } else {
                "misses the truth"
            }
        );
    }
    let o = &s.openings;
    out += &format!(
        "openings: recall {:.3} ({}/{}), facade precision {:.3} ({}/{}), windows as window {}/{}, doors as door {}/{}, sill cm median {} max {} (seen {}), head cm median {} max {} (seen {})\n",
        o.recall,
        o.recalled,
        o.truth,
        o.facade_precision,
        o.facade_precise,
        o.facade_detected,
        o.windows_as_window,
        o.windows_matched,
        o.doors_as_door,
        o.doors_matched,
        opt(o.median_sill_cm, 1),
        opt(o.max_sill_cm, 1),
        opt(o.max_seen_sill_cm, 1),
        opt(o.median_head_cm, 1),
        opt(o.max_head_cm, 1),
        opt(o.max_seen_head_cm, 1)
    );
    out
}

pub fn run(_global: &Global, args: ScoreArgs) -> Result<(), Failure> {
    let plan: Plan = load(&args.plan)?;
    let truth: Truth = load(&args.truth)?;
    let s = score(&plan, &truth);
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&s).map_err(Failure::runtime)?
        );
    } else {
        print!("{}", render(&s));
    }
    Ok(())
}
