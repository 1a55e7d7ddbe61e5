//! Things that stand in front of the building: tree crowns, hedges, cars,
//! fences. A plane that stands in front of a plane the scanner saw
//! directly, shadowing it, is an obstacle outside, not a wall of the
//! building: from outside, no facade stands in front of another, and what
//! is seen through windows stands behind the facade.
//!
//! "Seen directly" asks only about larger planes: a beam to the facade
//! may pass through the gaps of a crown, which does not make the facade
//! something seen through a window.

use super::FitInput;
use super::walls::Wall;

/// Points of a wall tried against the others.
const SAMPLES: usize = 200;
/// Beyond a point, a wall this far behind still counts as shadowed.
const REACH: f64 = 40.0;

/// Whether each wall stands in front of a directly seen wall for most of
/// its points.
pub fn in_front(input: &FitInput, walls: &[Wall]) -> Vec<bool> {
    let samples: Vec<Vec<([f64; 3], [f64; 3])>> = walls
        .iter()
        .map(|w| {
            let step = w.inliers.len().div_ceil(SAMPLES).max(1);
            w.inliers
                .iter()
                .step_by(step)
                .map(|&i| {
                    let s = input.setups[input.setup_of[i as usize] as usize];
                    (s, input.points[i as usize])
                })
                .collect()
        })
        .collect();
    let larger = |j: usize, k: usize| walls[j].inliers.len() > walls[k].inliers.len();
    // Most of its beams crossed no larger wall on the way.
    let direct: Vec<bool> = (0..walls.len())
        .map(|k| {
            let crossed = samples[k]
                .iter()
                .filter(|(s, p)| {
                    (0..walls.len()).any(|j| larger(j, k) && crosses(*s, *p, &walls[j]))
                })
                .count();
            2 * crossed < samples[k].len()
        })
        .collect();
    (0..walls.len())
        .map(|k| {
            let shadowing = samples[k]
                .iter()
                .filter(|(s, p)| {
                    (0..walls.len()).any(|j| j != k && direct[j] && shadows(*s, *p, &walls[j]))
                })
                .count();
            tracing::trace!(
                "obstacle test n {:?} d {:.3}: {shadowing} of {} shadow",
                walls[k].line.n,
                walls[k].line.d,
                samples[k].len()
            );
            2 * shadowing > samples[k].len()
        })
        .collect()
}

/// The beam from `s` to `p` passed through one of `w`'s height runs.
fn crosses(s: [f64; 3], p: [f64; 3], w: &Wall) -> bool {
    w.meets(s, p).is_some_and(|(t, u, z)| {
        t > 0.0
            && t < 0.99
            && u >= w.u[0]
            && u <= w.u[1]
            && w.runs.iter().any(|r| z >= r[0] && z <= r[1])
    })
}

/// The beam from `s` through `p`, carried on, meets `w` behind `p`, or
/// passes over its top (a crown in front of the facade and above it).
fn shadows(s: [f64; 3], p: [f64; 3], w: &Wall) -> bool {
    let (ds, dp) = (w.line.dist([s[0], s[1]]), w.line.dist([p[0], p[1]]));
    // Both in front of the wall's seen side, the point nearer to it.
    if ds <= 0.0 || dp <= 0.05 || dp >= ds {
        return false;
    }
    w.meets(s, p).is_some_and(|(t, u, z)| {
        let travelled = (t - 1.0) * ((p[0] - s[0]).powi(2) + (p[1] - s[1]).powi(2)).sqrt();
        u >= w.u[0] && u <= w.u[1] && z >= w.z_min() && travelled <= REACH
    })
}
