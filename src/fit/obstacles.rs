//! Things that stand in front of the building: tree crowns, hedges, cars,
//! fences. A plane that stands in front of a plane the scanner saw directly
//! (whose beams crossed no wall), shadowing it, is an obstacle outside, not
//! a wall of the building: from outside, no facade stands in front of
//! another, and what is seen through windows stands behind the facade.

use super::FitInput;
use super::walls::Wall;

/// Points of a wall tried against the others.
const SAMPLES: usize = 200;
/// Beyond a point, a wall this far behind still counts as shadowed.
const REACH: f64 = 40.0;

/// Whether each wall stands in front of a directly seen wall for most of
/// its points (whether it was seen directly itself depends on the other
/// obstacles, so it is not asked). `interior[i]`: point i's beam crossed a wall.
pub fn in_front(input: &FitInput, walls: &[Wall], interior: &[bool]) -> Vec<bool> {
    let direct: Vec<bool> = walls
        .iter()
        .map(|w| 2 * w.inliers.iter().filter(|&&i| !interior[i as usize]).count() > w.inliers.len())
        .collect();
    walls
        .iter()
        .enumerate()
        .map(|(k, w)| {
            let step = w.inliers.len().div_ceil(SAMPLES).max(1);
            let (mut tried, mut shadowing) = (0, 0);
            for &i in w.inliers.iter().step_by(step) {
                let p = input.points[i as usize];
                let s = input.setups[input.setup_of[i as usize] as usize];
                tried += 1;
                let behind = walls
                    .iter()
                    .enumerate()
                    .any(|(j, other)| j != k && direct[j] && shadows(s, p, other));
                shadowing += usize::from(behind);
            }
            tracing::trace!(
                "obstacle test n {:?} d {:.3}: {shadowing} of {tried} shadow",
                w.line.n,
                w.line.d
            );
            2 * shadowing > tried
        })
        .collect()
}

/// The beam from `s` through `p`, carried on, meets `w` behind `p`, or
/// passes over its top (a crown in front of the facade and above it).
fn shadows(s: [f64; 3], p: [f64; 3], w: &Wall) -> bool {
    let (ds, dp) = (w.line.dist([s[0], s[1]]), w.line.dist([p[0], p[1]]));
    // Both in front of the wall's seen side, the point nearer to it.
    if ds <= 0.0 || dp <= 0.05 || dp >= ds {
        return false;
    }
    let t = ds / (ds - dp);
    let at = |k: usize| s[k] + t * (p[k] - s[k]);
    let (x, y, z) = (at(0), at(1), at(2));
    let u = w.line.u([x, y]);
    let travelled = ((x - p[0]).powi(2) + (y - p[1]).powi(2)).sqrt();
    u >= w.u[0] && u <= w.u[1] && z >= w.z_min() && travelled <= REACH
}
