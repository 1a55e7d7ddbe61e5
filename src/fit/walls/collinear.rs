//! One wall per physical face: pieces on one line within the noise,
//! seen from the same side, are joined whatever lies between them, with
//! a joint line tested from each piece's moments (no points copied).

use rayon::prelude::*;

use super::face::face_line;
use super::{Wall, whole};
use crate::fit::line::Line;
use crate::fit::{FitInput, Params};

/// Pieces of one face on one line become one wall, whatever lies
/// between them (windows, doors, stretches no beam reached): groups of
/// pairwise-collinear pieces seen from the same side are refitted once on
/// the union of their points, each with the pieces it joined. Gaps that
/// beams show to be open are cut again later ([`crate::fit::gaps::split_open`]).
pub(super) fn join_collinear(
    input: &FitInput,
    params: &Params,
    walls: Vec<Wall>,
) -> Vec<(Wall, Vec<Wall>)> {
    let mut group: Vec<usize> = (0..walls.len()).collect();
    fn root(group: &mut [usize], mut i: usize) -> usize {
        while group[i] != i {
            group[i] = group[group[i]];
            i = group[i];
        }
        i
    }
    let moments: Vec<Moments> = walls
        .par_iter()
        .map(|w| Moments::of(input, &w.inliers))
        .collect();
    for i in 0..walls.len() {
        for j in i + 1..walls.len() {
            if root(&mut group, i) != root(&mut group, j)
                && collinear(&walls[i], &walls[j], [&moments[i], &moments[j]], params)
            {
                let (a, b) = (root(&mut group, i), root(&mut group, j));
                group[a.max(b)] = a.min(b);
            }
        }
    }
    let mut members: Vec<Vec<Wall>> = (0..walls.len()).map(|_| Vec::new()).collect();
    for (i, w) in walls.into_iter().enumerate() {
        let r = root(&mut group, i);
        members[r].push(w);
    }
    let pts = &input.points;
    let mut out = Vec::new();
    for mut set in members.into_iter().filter(|m| !m.is_empty()) {
        if set.len() == 1 {
            out.extend(set.pop().map(|w| (w, Vec::new())));
            continue;
        }
        let like = set[0].line;
        let mut inliers: Vec<u32> = set.iter().flat_map(|w| w.inliers.iter().copied()).collect();
        inliers.sort_unstable();
        inliers.dedup();
        if let Some((line, rms)) = face_line(
            inliers
                .iter()
                .map(|&k| [pts[k as usize][0], pts[k as usize][1]]),
            &like,
            params.noise,
        ) {
            // One wall (no gap is too long), which keeps its parts.
            out.extend(whole(input, line, inliers, rms).map(|w| (w, set)));
        }
    }
    out
}

/// Count, mean and covariance of a piece's points in the plan: what a
/// joint line fit needs, without the points.
struct Moments {
    n: f64,
    mean: [f64; 2],
    /// `[xx, xy, yy]`, per point.
    cov: [f64; 3],
}

impl Moments {
    fn of(input: &FitInput, inliers: &[u32]) -> Moments {
        let n = inliers.len().max(1) as f64;
        let xy = |i: &u32| [input.points[*i as usize][0], input.points[*i as usize][1]];
        let mut mean = [0.0; 2];
        for p in inliers.iter().map(xy) {
            mean = [mean[0] + p[0] / n, mean[1] + p[1] / n];
        }
        let mut cov = [0.0; 3];
        for p in inliers.iter().map(xy) {
            let (dx, dy) = (p[0] - mean[0], p[1] - mean[1]);
            cov = [
                cov[0] + dx * dx / n,
                cov[1] + dx * dy / n,
                cov[2] + dy * dy / n,
            ];
        }
        Moments { n, mean, cov }
    }

    /// The same points' spread, weighing as one point in a joint line.
    fn weighed_once(&self) -> Moments {
        Moments { n: 1.0, ..*self }
    }

    /// Mean squared distance of the points to `line`.
    fn msd(&self, line: &Line) -> f64 {
        let [a, b] = line.n;
        a * a * self.cov[0]
            + 2.0 * a * b * self.cov[1]
            + b * b * self.cov[2]
            + line.dist(self.mean).powi(2)
    }

    /// The total least squares line of both sets of points.
    fn joint(a: &Moments, b: &Moments, like: &Line) -> Line {
        let n = a.n + b.n;
        let mean = [
            (a.n * a.mean[0] + b.n * b.mean[0]) / n,
            (a.n * a.mean[1] + b.n * b.mean[1]) / n,
        ];
        let part = |m: &Moments, k: usize, i: usize, j: usize| {
            m.n / n * (m.cov[k] + (m.mean[i] - mean[i]) * (m.mean[j] - mean[j]))
        };
        let (cxx, cxy, cyy) = (
            part(a, 0, 0, 0) + part(b, 0, 0, 0),
            part(a, 1, 0, 1) + part(b, 1, 0, 1),
            part(a, 2, 1, 1) + part(b, 2, 1, 1),
        );
        let phi = 0.5 * (2.0 * cxy).atan2(cxx - cyy);
        let mut normal = [-phi.sin(), phi.cos()];
        if normal[0] * like.n[0] + normal[1] * like.n[1] < 0.0 {
            normal = [-normal[0], -normal[1]];
        }
        Line {
            n: normal,
            d: normal[0] * mean[0] + normal[1] * mean[1],
        }
    }
}

/// Seen from the same side and on one line within the noise: a line
/// fitted to both, each piece weighing the same, strays from each piece's
/// points by at most two sigma more than the piece's own line does (a
/// piece's own direction is too uncertain to extrapolate). Weighed by
/// their points, the joint line is the larger piece's own, and a short
/// piece seen far along a wall that bows (through a door, beyond a
/// partition) lies off it by more than the noise: from that line, each
/// may stray by two sigma and as much more as a finished wall may bow
/// between them ([`flatness`]), no more.
fn collinear(a: &Wall, b: &Wall, m: [&Moments; 2], params: &Params) -> bool {
    let dot = a.line.n[0] * b.line.n[0] + a.line.n[1] * b.line.n[1];
    if dot < 2f64.to_radians().cos() {
        return false;
    }
    let (ma, mb) = (
        a.line.at((a.u[0] + a.u[1]) / 2.0),
        b.line.at((b.u[0] + b.u[1]) / 2.0),
    );
    const COARSE: f64 = 0.3;
    if a.line.dist(mb).abs() > COARSE || b.line.dist(ma).abs() > COARSE {
        return false;
    }
    if stepped(a, b, params) {
        return false;
    }
    let tolerance = (2.0 * params.noise).max(params.cell / 2.0);
    let within = |joint: &Line, slack: f64| {
        [(a, m[0]), (b, m[1])]
            .iter()
            .all(|(w, m)| (m.msd(joint) - m.msd(&w.line)).max(0.0).sqrt() <= tolerance + slack)
    };
    let apart = (a.line.u(mb) - a.line.u(ma)).abs();
    within(
        &Moments::joint(&m[0].weighed_once(), &m[1].weighed_once(), &a.line),
        0.0,
    ) && within(&Moments::joint(m[0], m[1], &a.line), flatness(apart))
}

/// How far a finished wall may lie off a straight line between two points
/// `apart` metres apart along it, metres: DIN 18202 (2019), table 3, line
/// 6 (finished walls: 5 mm at 1 m, 10 mm at 4 m, 20 mm at 10 m, 25 mm at
/// 15 m and beyond), between those lengths linearly.
fn flatness(apart: f64) -> f64 {
    const LIMITS: [(f64, f64); 4] = [(1.0, 0.005), (4.0, 0.010), (10.0, 0.020), (15.0, 0.025)];
    let mut below = (0.0, 0.0);
    for (at, limit) in LIMITS {
        if apart <= at {
            let share = (apart - below.0) / (at - below.0);
            return below.1 + share * (limit - below.1);
        }
        below = (at, limit);
    }
    below.1
}

/// Pieces that meet (within a metre) with a step between their lines
/// where they meet, as deep as [`steps`](super::steps) takes apart: a
/// face and a recess, not one face. Farther apart, a short piece's
/// direction is too uncertain to extrapolate.
fn stepped(a: &Wall, b: &Wall, params: &Params) -> bool {
    const MEET: f64 = 1.0;
    let (b0, b1) = (a.line.u(b.line.at(b.u[0])), a.line.u(b.line.at(b.u[1])));
    let (b0, b1) = (b0.min(b1), b0.max(b1));
    let junction = if b0 >= a.u[1] {
        (b0 - a.u[1] <= MEET).then_some(a.u[1])
    } else if b1 <= a.u[0] {
        (a.u[0] - b1 <= MEET).then_some(a.u[0])
    } else {
        None
    };
    junction.is_some_and(|u| super::steps::is_step(b.line.dist(a.line.at(u)).abs(), params.noise))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A piece's points along y = `y` over `x`, `n` of them, alternating
    /// 1 cm either side, and its wall.
    fn piece(input: &mut FitInput, x: [f64; 2], y: f64, n: usize) -> (Wall, Moments) {
        let first = input.points.len() as u32;
        for k in 0..n {
            let along = x[0] + (x[1] - x[0]) * k as f64 / (n - 1) as f64;
            let noise = if k % 2 == 0 { 0.01 } else { -0.01 };
            input.points.push([along, y + noise, 1.5]);
            input.setup_of.push(0);
        }
        let inliers: Vec<u32> = (first..input.points.len() as u32).collect();
        let moments = Moments::of(input, &inliers);
        (Wall::between([x[0], y], [x[1], y]), moments)
    }

    #[test]
    fn a_short_piece_far_along_a_bowed_wall_joins_it_a_parallel_face_does_not() {
        let params = Params {
            noise: 0.01,
            ..Params::default()
        };
        let mut input = FitInput {
            setups: vec![[4.0, -8.0, 1.5]],
            ..FitInput::default()
        };
        // 8 m of the wall seen in the room, and 1.6 m of it through a door
        // in the partition beyond, 3 cm off the first piece's line where
        // the wall bows back: the noise allows 2.5 cm, and a bow over the
        // 7.8 m between them 1.6 more.
        let (long, long_m) = piece(&mut input, [0.0, 8.0], 0.0, 15_000);
        let (short, short_m) = piece(&mut input, [11.0, 12.6], 0.03, 190);
        assert!(collinear(&long, &short, [&long_m, &short_m], &params));
        assert!(collinear(&short, &long, [&short_m, &long_m], &params));
        // A face 8 cm behind is another face.
        let (behind, behind_m) = piece(&mut input, [11.0, 12.6], 0.08, 190);
        assert!(!collinear(&long, &behind, [&long_m, &behind_m], &params));
    }

    #[test]
    fn pieces_meeting_at_a_step_deeper_than_the_noise_are_two_faces() {
        let params = Params {
            noise: 0.03,
            ..Params::default()
        };
        let face = Wall::between([-2.5, 0.0], [0.5, 0.0]);
        // The recess 12 cm behind, from where the face ends.
        let recess = Wall::between([0.55, 0.12], [2.2, 0.12]);
        assert!(stepped(&face, &recess, &params));
        assert!(stepped(&recess, &face, &params));
        // The same face past a doorway, 2 cm off within the noise.
        let on = Wall::between([1.3, 0.02], [4.0, 0.02]);
        assert!(!stepped(&face, &on, &params));
        // Far apart, a step is not judged from the pieces' own lines.
        let far = Wall::between([3.0, 0.12], [5.0, 0.12]);
        assert!(!stepped(&face, &far, &params));
    }
}
