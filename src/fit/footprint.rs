//! The building's footprint as the scan knows it (a rectangle, shared by
//! the suggested setups and the rooms), and what is asked of such convex
//! rings: inside, area, where a ray runs inside.

use super::hull::cross;
use super::{FitInput, Plan};

/// The footprint as the scan knows it: the rectangle along the longest
/// wall that holds every wall's ends and every ceiling point (a footprint
/// seen from one side reaches at least as deep as its ceilings; buildings
/// are mostly rectangles, and a hull of what was seen would cut their
/// unseen corners off). Counter-clockwise.
pub fn footprint(plan: &Plan, input: &FitInput) -> Option<Vec<[f64; 2]>> {
    let longest = plan.walls.iter().max_by(|a, b| {
        let len = |w: &super::PlanWall| (w.end[0] - w.start[0]).hypot(w.end[1] - w.start[1]);
        len(a).total_cmp(&len(b))
    })?;
    let angle = (longest.end[1] - longest.start[1]).atan2(longest.end[0] - longest.start[0]);
    let (c, s) = (angle.cos(), angle.sin());
    let ceilings = input.points.iter().filter(|p| {
        plan.ceilings.iter().any(|k| {
            let [x0, y0, x1, y1] = k.bbox;
            (p[2] - k.z).abs() < 0.1 && (x0..=x1).contains(&p[0]) && (y0..=y1).contains(&p[1])
        })
    });
    let points = plan
        .walls
        .iter()
        .flat_map(|w| [w.start, w.end])
        .chain(ceilings.map(|p| [p[0], p[1]]));
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in points {
        let (u, v) = (p[0] * c + p[1] * s, -p[0] * s + p[1] * c);
        lo = [lo[0].min(u), lo[1].min(v)];
        hi = [hi[0].max(u), hi[1].max(v)];
    }
    if !(hi[0] - lo[0] > 0.5 && hi[1] - lo[1] > 0.5) {
        return None;
    }
    let back = |u: f64, v: f64| [u * c - v * s, u * s + v * c];
    Some(vec![
        back(lo[0], lo[1]),
        back(hi[0], lo[1]),
        back(hi[0], hi[1]),
        back(lo[0], hi[1]),
    ])
}

/// Inside (or on) the counter-clockwise convex polygon `hull`.
pub fn contains(hull: &[[f64; 2]], p: [f64; 2]) -> bool {
    (0..hull.len()).all(|i| cross(hull[i], hull[(i + 1) % hull.len()], p) >= 0.0)
}

/// The area of the polygon `hull`, m².
pub fn area(hull: &[[f64; 2]]) -> f64 {
    let twice: f64 = (0..hull.len())
        .map(|i| {
            let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum();
    twice.abs() / 2.0
}

/// Where the ray `o + t d` (t >= 0, in plan) runs inside the convex
/// counter-clockwise `hull`: from `t0`, entering through side `e0` (None
/// when `o` is inside), to `t1`, leaving through side `e1`. None when it
/// misses.
pub fn ray_span(
    hull: &[[f64; 2]],
    o: [f64; 2],
    d: [f64; 2],
) -> Option<(f64, Option<usize>, f64, usize)> {
    let (mut t0, mut t1, mut e0, mut e1) = (0.0f64, f64::INFINITY, None, None);
    for i in 0..hull.len() {
        let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
        // Inward normal of a counter-clockwise side.
        let n = [-(b[1] - a[1]), b[0] - a[0]];
        let dist = n[0] * (o[0] - a[0]) + n[1] * (o[1] - a[1]);
        let speed = n[0] * d[0] + n[1] * d[1];
        if speed.abs() < 1e-12 {
            if dist < 0.0 {
                return None;
            }
            continue;
        }
        let t = -dist / speed;
        if speed > 0.0 {
            if t > t0 {
                (t0, e0) = (t, Some(i));
            }
        } else if t < t1 {
            (t1, e1) = (t, Some(i));
        }
    }
    (t0 < t1).then_some((t0, e0, t1, e1?))
}
