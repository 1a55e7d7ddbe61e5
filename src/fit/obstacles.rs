//! Things that stand in front of the building: tree crowns, hedges, cars,
//! fences. A plane that stands in front of a plane the scanner saw
//! directly, shadowing it, or wholly before it within its length, is an
//! obstacle outside, not a wall of the building: from outside, no facade
//! stands in front of another, and what is seen through windows stands
//! behind the facade.
//!
//! "Seen directly" asks only about larger planes: a beam to the facade
//! may pass through the gaps of a crown, which does not make the facade
//! something seen through a window.

use super::FitInput;
use super::line::Line;
use super::walls::Wall;

/// Points of a wall tried against the others.
const SAMPLES: usize = 200;
/// Beyond a point, a wall this far behind still counts as shadowed.
const REACH: f64 = 40.0;

/// Up to [`SAMPLES`] of each wall's inliers, as (scanner, point).
fn samples(input: &FitInput, walls: &[Wall]) -> Vec<Vec<([f64; 3], [f64; 3])>> {
    walls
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
        .collect()
}

fn larger(walls: &[Wall], j: usize, k: usize) -> bool {
    walls[j].inliers.len() > walls[k].inliers.len()
}

/// Whether each wall was seen directly: most of its beams crossed no
/// larger wall on the way.
fn direct(walls: &[Wall], samples: &[Vec<([f64; 3], [f64; 3])>]) -> Vec<bool> {
    (0..walls.len())
        .map(|k| {
            let crossed = samples[k]
                .iter()
                .filter(|(s, p)| {
                    (0..walls.len()).any(|j| larger(walls, j, k) && crosses(*s, *p, &walls[j]))
                })
                .count();
            2 * crossed < samples[k].len()
        })
        .collect()
}

/// Walls that run out through a directly seen larger wall, less their
/// part in front of it: a partition's line carried on out through the
/// facade meets a car's end or a hedge in front, and nothing of the
/// building runs on in front of its facade.
pub fn cut_at_facades(input: &FitInput, walls: Vec<Wall>) -> Vec<Wall> {
    let samples = samples(input, &walls);
    let direct = direct(&walls, &samples);
    // The line of the facade each wall runs out through, if any.
    let facades: Vec<Option<Line>> = (0..walls.len())
        .map(|k| {
            (0..walls.len())
                .find(|&j| {
                    j != k
                        && direct[j]
                        && larger(&walls, j, k)
                        && runs_out_through(&walls[k], &walls[j])
                })
                .map(|j| walls[j].line)
        })
        .collect();
    walls
        .into_iter()
        .zip(facades)
        .filter_map(|(w, facade)| {
            let Some(facade) = facade else {
                return Some(w);
            };
            tracing::debug!("cut at a facade: {w}");
            let behind: Vec<u32> = w
                .inliers
                .iter()
                .copied()
                .filter(|&i| {
                    let p = input.points[i as usize];
                    facade.dist([p[0], p[1]]) <= 0.0
                })
                .collect();
            super::walls::whole(input, w.line, behind, w.rms)
        })
        .collect()
}

/// `k` crosses `j`'s line within both walls, well clear of `k`'s ends,
/// at more than 30° to it.
fn runs_out_through(k: &Wall, j: &Wall) -> bool {
    let (a, b) = (k.line.at(k.u[0]), k.line.at(k.u[1]));
    let (da, db) = (j.line.dist(a), j.line.dist(b));
    let cos = (k.line.n[0] * j.line.n[0] + k.line.n[1] * j.line.n[1]).abs();
    if cos > 0.5 || da.min(db) > -CLEAR || da.max(db) < CLEAR {
        return false;
    }
    let t = da / (da - db);
    let at = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
    let u = j.line.u(at);
    u >= j.u[0] && u <= j.u[1]
}

/// Whether each wall stands in front of a directly seen wall for most of
/// its points.
pub fn in_front(input: &FitInput, walls: &[Wall]) -> Vec<bool> {
    let samples = samples(input, walls);
    let larger = |j: usize, k: usize| larger(walls, j, k);
    let direct = direct(walls, &samples);
    // From a setup among walls (a room scanned inside), walls stand on
    // every side of the scanner.
    let outside: Vec<bool> = input
        .setups
        .iter()
        .map(|s| !super::openings::enclosed(walls, *s))
        .collect();
    (0..walls.len())
        .map(|k| {
            let from_outside = walls[k]
                .inliers
                .iter()
                .all(|&i| outside[input.setup_of[i as usize] as usize]);
            let before = from_outside
                && (0..walls.len()).any(|j| {
                    j != k
                        && direct[j]
                        && larger(j, k)
                        && stands_before(&samples[k], &walls[k], &walls[j])
                });
            if before {
                return true;
            }
            let shadowing = samples[k]
                .iter()
                .filter(|(s, p)| {
                    (0..walls.len())
                        .any(|j| j != k && direct[j] && shadows(*s, *p, &walls[j], larger(j, k)))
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

/// Clear of a wall's face: a return that meets it stands off it by less.
const CLEAR: f64 = 0.5;

/// `k` stands wholly in front of `j`, mostly within `j`'s length (or
/// [`CLEAR`] past an end: a tree at the building's corner), on the side
/// every scanner that saw `k` stood: from outside, nothing of the
/// building stands there but what is built onto the facade, and that
/// touches it.
fn stands_before(seen_from: &[([f64; 3], [f64; 3])], k: &Wall, j: &Wall) -> bool {
    let ends = [k.line.at(k.u[0]), k.line.at(k.u[1])];
    let scanners_before = seen_from
        .iter()
        .all(|(s, _)| j.line.dist([s[0], s[1]]) > CLEAR);
    let (a, b) = {
        let (ua, ub) = (j.line.u(ends[0]), j.line.u(ends[1]));
        (ua.min(ub), ua.max(ub))
    };
    let [lo, hi] = [j.u[0] - CLEAR, j.u[1] + CLEAR];
    let within = hi.min(b) - lo.max(a);
    // Across `j` (a plane through a crown), its foot's middle must be.
    let mostly_within = if b - a < 2.0 * CLEAR {
        (a + b) / 2.0 >= lo && (a + b) / 2.0 <= hi
    } else {
        2.0 * within >= b - a
    };
    scanners_before && mostly_within && ends.iter().all(|&e| j.line.dist(e) > CLEAR)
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
/// passes over its top (a crown in front of the facade and above it), or,
/// when `w` is the larger, under its foot: a beam down to a car's flank
/// or a hedge would have reached the ground in front of the facade.
fn shadows(s: [f64; 3], p: [f64; 3], w: &Wall, larger: bool) -> bool {
    let (ds, dp) = (w.line.dist([s[0], s[1]]), w.line.dist([p[0], p[1]]));
    // Both in front of the wall's seen side, the point nearer to it.
    if ds <= 0.0 || dp <= 0.05 || dp >= ds {
        return false;
    }
    w.meets(s, p).is_some_and(|(t, u, z)| {
        let travelled = (t - 1.0) * ((p[0] - s[0]).powi(2) + (p[1] - s[1]).powi(2)).sqrt();
        u >= w.u[0] && u <= w.u[1] && (larger || z >= w.z_min()) && travelled <= REACH
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A wall from `a` to `b` with `runs` and `inliers`, facing `seen_from`
    /// as fitted walls face their scanner.
    fn wall(
        a: [f64; 2],
        b: [f64; 2],
        runs: [f64; 2],
        inliers: std::ops::Range<u32>,
        seen_from: [f64; 3],
    ) -> Wall {
        let mut line = Line::fit([a, b].into_iter(), &Line::from_angle(0.0, 0.0))
            .unwrap()
            .0;
        if line.dist([seen_from[0], seen_from[1]]) < 0.0 {
            line = line.flipped();
        }
        let (ua, ub) = (line.u(a), line.u(b));
        Wall {
            inliers: inliers.collect(),
            ..Wall::bare(line, [ua.min(ub), ua.max(ub)], vec![runs])
        }
    }

    /// Points on a vertical rectangle over `a`..`b` and `z`, all seen
    /// from `setup` 0.
    fn face(input: &mut FitInput, a: [f64; 2], b: [f64; 2], z: [f64; 2], n: usize) {
        for k in 0..n {
            let (s, t) = ((k % 20) as f64 / 19.0, (k / 20) as f64 / (n / 20) as f64);
            input.points.push([
                a[0] + s * (b[0] - a[0]),
                a[1] + s * (b[1] - a[1]),
                z[0] + t * (z[1] - z[0]),
            ]);
            input.setup_of.push(0);
        }
    }

    const SCANNER: [f64; 3] = [8.0, -12.0, 1.6];

    /// A facade along y = 0 from x 0 to 16, scanned from 12 m out.
    fn street() -> (FitInput, Wall) {
        let mut input = FitInput {
            setups: vec![SCANNER],
            ..FitInput::default()
        };
        face(&mut input, [0.0, 0.0], [16.0, 0.0], [0.0, 6.0], 2000);
        let facade = wall([0.0, 0.0], [16.0, 0.0], [0.0, 6.0], 0..2000, SCANNER);
        (input, facade)
    }

    #[test]
    fn a_cars_flank_below_the_scanner_is_in_front_of_the_building() {
        // Beams down to it, carried on, reach the ground before the facade.
        let (mut input, facade) = street();
        face(&mut input, [4.0, -3.5], [8.5, -3.5], [0.2, 1.4], 400);
        let car = wall([4.0, -3.5], [8.5, -3.5], [0.2, 1.4], 2000..2400, SCANNER);
        assert_eq!(in_front(&input, &[facade, car]), [false, true]);
    }

    #[test]
    fn a_plane_across_a_tree_before_the_facades_end_is_in_front_of_it() {
        // Beams to it, carried on, mostly pass beyond the facade's end.
        let (mut input, facade) = street();
        face(&mut input, [13.5, -6.0], [13.5, -3.5], [0.0, 5.0], 300);
        let tree = wall([13.5, -6.0], [13.5, -3.5], [0.0, 5.0], 2000..2300, SCANNER);
        assert_eq!(in_front(&input, &[facade, tree]), [false, true]);
    }

    #[test]
    fn a_crown_reaching_past_the_facades_end_is_in_front_of_it() {
        // 2.5 m across, 1.4 m of it past the end, 17° to the facade.
        let (mut input, facade) = street();
        face(&mut input, [14.9, -3.4], [17.3, -2.6], [0.0, 6.8], 600);
        let tree = wall([14.9, -3.4], [17.3, -2.6], [0.0, 6.8], 2000..2600, SCANNER);
        assert_eq!(in_front(&input, &[facade, tree]), [false, true]);
    }

    #[test]
    fn the_front_of_a_wing_past_the_facades_end_is_not_in_front_of_it() {
        // An L's wing stands forward of the facade from its end on.
        let (mut input, facade) = street();
        face(&mut input, [16.0, -5.0], [22.0, -5.0], [0.0, 6.0], 1500);
        let wing = wall([16.0, -5.0], [22.0, -5.0], [0.0, 6.0], 2000..3500, SCANNER);
        assert_eq!(in_front(&input, &[facade, wing]), [false, false]);
    }

    #[test]
    fn a_row_of_cars_and_crowns_reaching_past_the_facades_end_is_in_front_of_it() {
        let (mut input, facade) = street();
        face(&mut input, [-3.0, -4.0], [6.0, -4.0], [0.0, 5.0], 600);
        let row = wall([-3.0, -4.0], [6.0, -4.0], [0.0, 5.0], 2000..2600, SCANNER);
        assert_eq!(in_front(&input, &[facade, row]), [false, true]);
    }

    #[test]
    fn a_partitions_line_run_out_through_the_facade_to_a_cars_end_is_cut_at_the_facade() {
        // One plane at x = 4: a partition seen through windows (y 0.3 to
        // 6) and, in line with it, the end of a car parked along the kerb
        // (y -3.9 to -2.1).
        let (mut input, facade) = street();
        face(&mut input, [4.0, -3.9], [4.0, -2.1], [0.2, 1.4], 200);
        face(&mut input, [4.0, 0.3], [4.0, 6.0], [0.5, 3.0], 600);
        let line = wall([4.0, -3.9], [4.0, 6.0], [0.2, 3.0], 2000..2800, SCANNER);
        let cut = cut_at_facades(&input, vec![facade, line]);
        assert_eq!(cut.len(), 2);
        assert_eq!(cut[0].inliers.len(), 2000, "the facade stays whole");
        let partition = &cut[1];
        assert_eq!(partition.inliers.len(), 600);
        let ends = [
            partition.line.at(partition.u[0]),
            partition.line.at(partition.u[1]),
        ];
        let (lo, hi) = (ends[0][1].min(ends[1][1]), ends[0][1].max(ends[1][1]));
        assert!(
            (lo - 0.3).abs() < 0.01 && (hi - 6.0).abs() < 0.01,
            "{ends:?}"
        );
    }

    #[test]
    fn inside_a_room_a_wall_before_a_farther_one_is_not_an_obstacle() {
        // The scanner stands among four walls; the near one at y = 3 has
        // the far one at y = 8 behind it, seen through a door.
        let mut input = FitInput {
            setups: vec![[5.0, 0.0, 1.6]],
            ..FitInput::default()
        };
        let sides = [
            ([0.0, -3.0], [10.0, -3.0]),
            ([10.0, -3.0], [10.0, 3.0]),
            ([0.0, 3.0], [0.0, -3.0]),
            ([0.0, 8.0], [10.0, 8.0]),
            ([2.0, 3.0], [4.0, 3.0]),
        ];
        let n = [2000, 1000, 1000, 1500, 300];
        let mut walls = Vec::new();
        for (&(a, b), &n) in sides.iter().zip(&n) {
            let first = input.points.len() as u32;
            face(&mut input, a, b, [0.0, 3.0], n);
            let seen_from = input.setups[0];
            walls.push(wall(a, b, [0.0, 3.0], first..first + n as u32, seen_from));
        }
        assert!(in_front(&input, &walls).iter().all(|out| !out));
    }
}
