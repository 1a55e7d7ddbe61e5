//! `fenestra score PLAN TRUTH`: a plan against a simulator's ground truth.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use fenestra::fit::Plan;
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
        "{name:<8} {:>7} {:>6} {:>6} {:>6.3} {:>6.3} {:>8} {:>8} {:>8} {:>8} {:>6.3} {:>6.3}",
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
        s.iou
    )
}

pub fn render(s: &Score) -> String {
    let mut out = format!(
        "stories: truth {}, plan {}; points explained {:.1}%\n",
        s.truth_stories,
        s.plan_stories,
        s.explained * 100.0
    );
    out += "story    ceil cm  truth detect recall  prec.  off cm  p90 cm   ang deg  p90 deg  cover    IoU\n";
    for st in &s.stories {
        out += &row(&st.story.to_string(), st);
        out += "\n";
    }
    out += &row("all", &s.overall);
    out += "\n";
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
