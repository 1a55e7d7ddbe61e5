//! One wall per physical face: pieces on one line within the noise,
//! seen from the same side, are joined whatever lies between them, with
//! a joint line tested from each piece's moments (no points copied), pair
//! by pair, and for the group as a whole where a chain of pairs is off
//! one line.

use rayon::prelude::*;

use super::face::face_line;
use super::{Wall, whole};
use crate::fit::line::Line;
use crate::fit::{FitInput, Params};

/// Pieces of one face on one line become one wall, whatever lies
/// between them (windows, doors, stretches no beam reached): groups of
/// collinear pieces seen from the same side ([`collinear_groups`]) are
/// refitted once on the union of their points, each with the pieces it
/// joined. Gaps that beams show to be open are cut again later
/// ([`crate::fit::gaps::split_open`]).
pub(super) fn join_collinear(
    input: &FitInput,
    params: &Params,
    walls: Vec<Wall>,
) -> Vec<(Wall, Vec<Wall>)> {
    let moments: Vec<Moments> = walls
        .par_iter()
        .map(|w| Moments::of(input, &w.inliers))
        .collect();
    let groups = collinear_groups(&walls, &moments, params);
    let mut members: Vec<Vec<Wall>> = (0..walls.len()).map(|_| Vec::new()).collect();
    for (w, g) in walls.into_iter().zip(groups) {
        members[g].push(w);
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

/// Each piece's group (the index of its first member): chains of
/// collinear pairs, as long as the points of a chain lie on one line
/// within the noise. Where they do not, the chain joined two surfaces (a
/// short piece tilted between two parallel faces 15 cm apart, within the
/// noise of each), and its pairs join again best first (by how far the
/// line of both leaves either off), two groups only where each of their
/// pieces lies on the line of all ([`one_line`]).
fn collinear_groups(walls: &[Wall], moments: &[Moments], params: &Params) -> Vec<usize> {
    let mut pairs: Vec<(f64, usize, usize)> = (0..walls.len())
        .into_par_iter()
        .flat_map_iter(|i| {
            (i + 1..walls.len()).filter_map(move |j| {
                let (a, b, ma, mb) = (&walls[i], &walls[j], &moments[i], &moments[j]);
                collinear(a, b, [ma, mb], params).then(|| {
                    let joint = ma.plus(mb).line(&a.line);
                    let off = misfit(ma, &joint, &a.line).max(misfit(mb, &joint, &b.line));
                    (off, i, j)
                })
            })
        })
        .collect();
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0).then((a.1, a.2).cmp(&(b.1, b.2))));
    let (chains, members) = joined(walls.len(), &pairs, |_| true);
    let two_surfaces: Vec<bool> = members
        .iter()
        .map(|m| m.len() > 1 && rms_off_one_line(walls, moments, m) > ONE_FACE * params.noise)
        .collect();
    let within: Vec<(f64, usize, usize)> = pairs
        .into_iter()
        .filter(|&(_, i, _)| two_surfaces[chains[i]])
        .collect();
    let (regrouped, _) = joined(walls.len(), &within, |groups| {
        one_line(walls, moments, groups, params)
    });
    (0..walls.len())
        .map(|k| {
            if two_surfaces[chains[k]] {
                regrouped[k]
            } else {
                chains[k]
            }
        })
        .collect()
}

/// A chain's points lie this many sigma of the noise off their line, rms,
/// at most: a face's do within the noise, its bow and registration error.
const ONE_FACE: f64 = 2.0;

/// Groups of `n` pieces joined along `pairs` in their order, two groups
/// only where `accept` takes their members: each piece's group (the index
/// of its first member), and each group's members.
fn joined(
    n: usize,
    pairs: &[(f64, usize, usize)],
    accept: impl Fn([&[usize]; 2]) -> bool,
) -> (Vec<usize>, Vec<Vec<usize>>) {
    let mut group: Vec<usize> = (0..n).collect();
    let mut members: Vec<Vec<usize>> = (0..n).map(|i| vec![i]).collect();
    for &(_, i, j) in pairs {
        let (a, b) = (group[i].min(group[j]), group[i].max(group[j]));
        if a == b || !accept([&members[a], &members[b]]) {
            continue;
        }
        let moved = std::mem::take(&mut members[b]);
        for &k in &moved {
            group[k] = a;
        }
        members[a].extend(moved);
    }
    (group, members)
}

/// How far the points of `members` lie off the line fitted to all of
/// them, rms.
fn rms_off_one_line(walls: &[Wall], moments: &[Moments], members: &[usize]) -> f64 {
    let Some(sum) = summed(moments, members.iter().copied()) else {
        return 0.0;
    };
    sum.msd(&sum.line(&walls[members[0]].line)).sqrt()
}

/// The moments of `members`' points together.
fn summed(moments: &[Moments], members: impl Iterator<Item = usize>) -> Option<Moments> {
    members
        .map(|k| moments[k].clone())
        .reduce(|a, b| a.plus(&b))
}

/// Whether every piece of both groups lies on the line fitted to all of
/// their points: off it by at most two sigma, and as much more as a
/// finished wall may bow over their span ([`flatness`]), more than off
/// its own line.
fn one_line(walls: &[Wall], moments: &[Moments], groups: [&[usize]; 2], params: &Params) -> bool {
    let all = || groups.iter().flat_map(|g| g.iter().copied());
    let Some(sum) = summed(moments, all()) else {
        return true;
    };
    let line = sum.line(&walls[groups[0][0]].line);
    let (lo, hi) = all()
        .flat_map(|k| walls[k].u.map(|u| line.u(walls[k].line.at(u))))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), u| {
            (lo.min(u), hi.max(u))
        });
    let tolerance = pair_tolerance(params) + flatness(hi - lo);
    all().all(|k| misfit(&moments[k], &line, &walls[k].line) <= tolerance)
}

/// How much farther, rms, a piece's points lie from `joint` than from
/// `own`, its own line.
fn misfit(m: &Moments, joint: &Line, own: &Line) -> f64 {
    (m.msd(joint) - m.msd(own)).max(0.0).sqrt()
}

/// How far off a joint line a piece may lie beyond its own line's fit:
/// two sigma, and half a cell (the Hough stage's resolution).
fn pair_tolerance(params: &Params) -> f64 {
    (2.0 * params.noise).max(params.cell / 2.0)
}

/// Count, mean and covariance of a piece's points in the plan: what a
/// joint line fit needs, without the points.
#[derive(Clone)]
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

    /// The moments of both sets of points together.
    fn plus(&self, b: &Moments) -> Moments {
        let n = self.n + b.n;
        let mean = [
            (self.n * self.mean[0] + b.n * b.mean[0]) / n,
            (self.n * self.mean[1] + b.n * b.mean[1]) / n,
        ];
        let part = |m: &Moments, k: usize, i: usize, j: usize| {
            m.n / n * (m.cov[k] + (m.mean[i] - mean[i]) * (m.mean[j] - mean[j]))
        };
        let cov = [
            part(self, 0, 0, 0) + part(b, 0, 0, 0),
            part(self, 1, 0, 1) + part(b, 1, 0, 1),
            part(self, 2, 1, 1) + part(b, 2, 1, 1),
        ];
        Moments { n, mean, cov }
    }

    /// The total least squares line of the points, its normal on the side
    /// of `like`'s.
    fn line(&self, like: &Line) -> Line {
        let [cxx, cxy, cyy] = self.cov;
        let phi = 0.5 * (2.0 * cxy).atan2(cxx - cyy);
        let mut normal = [-phi.sin(), phi.cos()];
        if normal[0] * like.n[0] + normal[1] * like.n[1] < 0.0 {
            normal = [-normal[0], -normal[1]];
        }
        Line {
            n: normal,
            d: normal[0] * self.mean[0] + normal[1] * self.mean[1],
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
    let tolerance = pair_tolerance(params);
    let within = |joint: &Line, slack: f64| {
        [(a, m[0]), (b, m[1])]
            .iter()
            .all(|(w, m)| misfit(m, joint, &w.line) <= tolerance + slack)
    };
    let apart = (a.line.u(mb) - a.line.u(ma)).abs();
    within(
        &m[0].weighed_once().plus(&m[1].weighed_once()).line(&a.line),
        0.0,
    ) && within(&m[0].plus(m[1]).line(&a.line), flatness(apart))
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

    /// A scan with 1 cm of noise, no points yet, its scanner at `setup`.
    fn scene(setup: [f64; 3]) -> (Params, FitInput) {
        let params = Params {
            noise: 0.01,
            ..Params::default()
        };
        let input = FitInput {
            setups: vec![setup],
            ..FitInput::default()
        };
        (params, input)
    }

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
        let (params, mut input) = scene([4.0, -8.0, 1.5]);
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
    fn a_piece_tilted_between_two_parallel_faces_joins_one_of_them_not_both() {
        let (params, mut input) = scene([10.0, -12.0, 1.5]);
        // A plane of the top story and, 15 cm behind it, the back wall
        // (generated 27 from 12 m farther back), with a short piece of the
        // plane far along: the short piece is within the noise of a line
        // to the back wall, tilted half a degree.
        let (plane, plane_m) = piece(&mut input, [9.75, 14.35], 0.0, 769);
        let (short, short_m) = piece(&mut input, [0.85, 1.74], 0.0, 154);
        let (back, back_m) = piece(&mut input, [16.22, 19.5], 0.15, 1283);
        assert!(collinear(&short, &back, [&short_m, &back_m], &params));
        assert!(!collinear(&plane, &back, [&plane_m, &back_m], &params));
        let groups = collinear_groups(&[plane, short, back], &[plane_m, short_m, back_m], &params);
        assert_eq!(groups, vec![0, 0, 2], "the short piece with its plane");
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
