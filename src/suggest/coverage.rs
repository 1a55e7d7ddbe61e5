//! How much of the building's interior the scan has covered, as field
//! crews know it from mobile-mapping quality maps: the share of the
//! footprint (story by story, in 50 cm cells) whose ceiling was seen,
//! whose floor was seen, and both.

use rustc_hash::FxHashSet;
use serde::Serialize;

use super::model::{CELL, cell};
use crate::fit::footprint::{area, contains, footprint};
use crate::fit::{FitInput, Plan};

/// A point this close to a story's ceiling or floor height is on it.
const ON: f64 = 0.1;

#[derive(Debug, Clone, Copy, Default, Serialize, PartialEq)]
pub struct InteriorCoverage {
    pub ceiling: f64,
    pub floor: f64,
    pub both: f64,
}

/// The shares of the footprint's cells, over every story, with ceiling
/// points, with floor points (of stories whose floor was seen at all),
/// and with both. `None` without a footprint.
pub fn interior_coverage(plan: &Plan, input: &FitInput) -> Option<InteriorCoverage> {
    let hull = footprint(plan, input)?;
    let stories = &plan.stories;
    let mut ceiling: Vec<FxHashSet<(i64, i64)>> = vec![FxHashSet::default(); stories.len()];
    let mut floor = ceiling.clone();
    for p in &input.points {
        if !contains(&hull, [p[0], p[1]]) {
            continue;
        }
        let cell = cell(p[0], p[1]);
        for (k, s) in stories.iter().enumerate() {
            if (p[2] - s.ceiling_z).abs() < ON {
                ceiling[k].insert(cell);
            } else if (p[2] - s.floor_z).abs() < ON {
                floor[k].insert(cell);
            }
        }
    }
    let cells = (area(&hull) / (CELL * CELL)).max(1.0) * stories.len().max(1) as f64;
    let count = |sets: &[FxHashSet<(i64, i64)>]| sets.iter().map(|s| s.len()).sum::<usize>() as f64;
    let both: usize = ceiling
        .iter()
        .zip(&floor)
        .map(|(c, f)| c.intersection(f).count())
        .sum();
    let share = |n: f64| ((n / cells).min(1.0) * 1000.0).round() / 1000.0;
    Some(InteriorCoverage {
        ceiling: share(count(&ceiling)),
        floor: share(count(&floor)),
        both: share(both as f64),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::plan::PlanWall;

    fn wall(start: [f64; 2], end: [f64; 2]) -> PlanWall {
        PlanWall {
            inliers: 100,
            ..PlanWall::plain(0, start, end, [0.0, -1.0])
        }
    }

    #[test]
    fn ceiling_over_the_west_half_and_floor_over_the_south_half() {
        let walls = vec![wall([0.0, 0.0], [10.0, 0.0]), wall([0.0, 8.0], [10.0, 8.0])];
        let plan = crate::suggest::one_story_plan(walls, Vec::new());
        let mut points = Vec::new();
        for i in 0..20 {
            for j in 0..16 {
                let (x, y) = (i as f64 * 0.5 + 0.25, j as f64 * 0.5 + 0.25);
                if x < 5.0 {
                    points.push([x, y, 3.0]);
                }
                if y < 4.0 {
                    points.push([x, y, 0.0]);
                }
            }
        }
        let input = FitInput {
            setup_of: vec![0; points.len()],
            points,
            setups: vec![[5.0, -10.0, 1.5]],
        };
        let c = interior_coverage(&plan, &input).unwrap();
        assert_eq!(
            c,
            InteriorCoverage {
                ceiling: 0.5,
                floor: 0.5,
                both: 0.25
            }
        );
    }
}
