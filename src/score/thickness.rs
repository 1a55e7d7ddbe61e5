//! Wall thickness against the truth (protocol/score.md, "Thickness"): of
//! the recalled faces, those whose plan wall says its thickness was
//! measured, and how far that is off.

use serde::Serialize;

use super::{MIN_RETURNS, matches, percentile};
use crate::fit::{Plan, ThicknessSource};
use crate::simulate::Truth;

#[derive(Debug, Clone, Default, Serialize)]
pub struct ThicknessScore {
    /// Counted truth faces (`MIN_RETURNS`) whose nearest matching plan
    /// wall has a thickness.
    pub walls: usize,
    /// Of those, the plan walls whose thickness was measured.
    pub measured: usize,
    /// |plan − truth| over the measured, cm.
    pub median_error_cm: Option<f64>,
    pub max_error_cm: Option<f64>,
}

/// `plan_story(k)`: the plan story matched to truth story `k`, if any.
pub fn score(
    plan: &Plan,
    truth: &Truth,
    plan_story: impl Fn(usize) -> Option<usize>,
) -> ThicknessScore {
    let mut walls = 0;
    let mut errors = Vec::new();
    for t in truth.walls.iter().filter(|t| t.returns >= MIN_RETURNS) {
        let (Some(k), Some(truth_thickness)) = (plan_story(t.face.story), t.face.thickness) else {
            continue;
        };
        let nearest = plan
            .walls_of(k)
            .filter_map(|w| matches(&t.face, w).map(|m| (w, m.0)))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        let Some(thickness) = nearest.and_then(|(w, _)| w.thickness) else {
            continue;
        };
        walls += 1;
        if thickness.source == ThicknessSource::Measured {
            errors.push((thickness.value - truth_thickness).abs() * 100.0);
        }
    }
    ThicknessScore {
        walls,
        measured: errors.len(),
        median_error_cm: percentile(&mut errors, 0.5),
        max_error_cm: errors.iter().copied().reduce(f64::max),
    }
}
