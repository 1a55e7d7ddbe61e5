//! A refined wall runs on past the stretch its proposal covered. A
//! proposal is made of vertical cells, and where a wall is seen only
//! sparsely or only in a band under the ceiling (above the furniture
//! across a room) its cells are not vertical and propose nothing; the
//! line fitted to its well-seen stretch says where the rest of it lies.

use super::judge::concentrated_offsets;
use super::{MIN_INLIERS, Proposal};
use crate::fit::cells::Grid;
use crate::fit::line::Line;
use crate::fit::order_stats::{median, span};
use crate::fit::{FitInput, Params};

/// Points past a wall's end continue it where they stand as face over
/// this many stretches of [`BIN`] along it (half a metre of wall), and
/// are as many as a wall's least ([`MIN_INLIERS`]). The face of a wall
/// crossing the line, or a post on it, covers one or two; a few returns
/// past a corner are no wall.
const MIN_BINS: usize = 5;
const BIN: f64 = 0.1;
/// A stretch is face where its points rise this far, metres: the floor
/// and the ceiling along the line are level, and go on everywhere.
const FACE_RISE: f64 = 0.2;
/// Grown points lie within the heights of the wall's own, this much to
/// spare, metres: the story above has its own walls on the same line.
const Z_SPARE: f64 = 0.3;
/// A wall's last stretch of face past its end is at least a `TAIL`-th as
/// dense as its typical one there.
const TAIL: f64 = 10.0;
/// Steps per end, at most (each goes on by up to the longest gap).
const MAX_STEPS: usize = 64;

/// Adds to `inliers` (the points within `band` of `line`) those that
/// continue the wall past either end: step by step ([`step`]), each
/// taking the face up to the longest gap a wall may have
/// (`params.max_gap`) beyond the end so far. Face off the line, to one
/// side of the band, is a stretch of wall this line does not fit (its
/// angle, from a short stretch, a little off; or a wall of its own): it
/// is returned as a proposal, a line through it and the span of that
/// face.
pub(super) fn grow(
    input: &FitInput,
    grid: &Grid,
    params: &Params,
    line: &Line,
    inliers: &mut Vec<u32>,
    band: f64,
) -> Vec<Proposal> {
    let pts = &input.points;
    let Some(front) = seen_from_front(input, line, inliers) else {
        return Vec::new();
    };
    let (lo, hi) = span(inliers.iter().map(|&i| line.u(xy(pts, i))));
    let (z_lo, z_hi) = span(inliers.iter().map(|&i| pts[i as usize][2]));
    let along = Along {
        input,
        grid,
        params,
        line,
        band,
        front,
        z: [z_lo - Z_SPARE, z_hi + Z_SPARE],
    };
    let mut onward = Vec::new();
    for sign in [1.0, -1.0] {
        let mut end = if sign > 0.0 { hi } else { lo };
        for _ in 0..MAX_STEPS {
            match along.step(end, sign) {
                Step::More(more) => {
                    let (a, b) = span(more.iter().map(|&i| line.u(xy(pts, i))));
                    end = if sign > 0.0 { b } else { a };
                    inliers.extend(more);
                }
                Step::Onward(proposal) => {
                    onward.push(proposal);
                    break;
                }
                Step::Done => break,
            }
        }
    }
    onward
}

/// A wall's line and what a step along it looks for: points within
/// `band`, seen from the side most of the wall was (`front`), at its
/// heights `z`.
struct Along<'a> {
    input: &'a FitInput,
    grid: &'a Grid,
    params: &'a Params,
    line: &'a Line,
    band: f64,
    front: bool,
    z: [f64; 2],
}

/// What a step past a wall's end finds.
enum Step {
    /// Face about the line: the wall goes on.
    More(Vec<u32>),
    /// Face off the line: a wall of its own, maybe.
    Onward(Proposal),
    /// No face, or no plane's (foliage spreads over the band).
    Done,
}

impl Along<'_> {
    /// The step from `end` in direction `sign`: the face ([`face`]) up to
    /// the longest gap further, if it holds a wall's least points and
    /// they gather as a plane's.
    fn step(&self, end: f64, sign: f64) -> Step {
        let (input, line) = (self.input, self.line);
        let pts = &input.points;
        let u_of = |i: u32| line.u(xy(pts, i));
        let reach = end + sign * self.params.max_gap;
        let window = [end.min(reach), end.max(reach)];
        let mut near = self
            .grid
            .near_line(pts, line, window, self.band, self.params.cell);
        near.retain(|&i| {
            let s = input.setups[input.setup_of[i as usize] as usize];
            sign * (u_of(i) - end) > 0.0
                && (self.z[0]..=self.z[1]).contains(&pts[i as usize][2])
                && (line.dist([s[0], s[1]]) > 0.0) == self.front
        });
        let bins = (self.params.max_gap / BIN).ceil() as usize + 1;
        let bin = |i: u32| (((u_of(i) - end) * sign / BIN) as usize).min(bins - 1);
        let more = face(&near, bin, |i| pts[i as usize][2], bins);
        if more.len() < MIN_INLIERS {
            return Step::Done;
        }
        let mut offsets: Vec<f64> = more.iter().map(|&i| line.dist(xy(pts, i))).collect();
        // A step's points lie about the line (their median within a third
        // of the band, the wall's own sigma), not along one edge of the
        // band: a line a degree or two off the wall's (through a face and
        // its recess) leaves the wall as it runs on.
        let off = median(&mut offsets).unwrap_or(0.0);
        tracing::trace!(
            "growing n {:?} d {:.3} past {end:.2}: {} points, median {off:.4} of band {:.4}",
            line.n,
            line.d,
            more.len(),
            self.band
        );
        if !concentrated_offsets(offsets.iter().map(|d| d - off), self.band) {
            return Step::Done;
        }
        if off.abs() <= self.band / 3.0 {
            return Step::More(more);
        }
        let shifted = Line {
            d: line.d + off,
            ..*line
        };
        // Over the face found, not the window: past a corner the ground
        // goes on along the line.
        let (a, b) = span(more.iter().map(|&i| u_of(i)));
        Step::Onward((shifted, [a, b]))
    }
}

fn xy(points: &[[f64; 3]], i: u32) -> [f64; 2] {
    [points[i as usize][0], points[i as usize][1]]
}

/// The points of a step that stand as face: in stretches of [`BIN`]
/// (`bin` of a point, of `bins`) where they rise [`FACE_RISE`], up to the
/// last such stretch at least a tenth as dense as the step's median one
/// (past a corner a few mixed pixels and clutter go on along the line);
/// none if fewer than [`MIN_BINS`] stretches are face.
fn face(
    points: &[u32],
    bin: impl Fn(u32) -> usize,
    z: impl Fn(u32) -> f64,
    bins: usize,
) -> Vec<u32> {
    let mut rise = vec![(f64::INFINITY, f64::NEG_INFINITY, 0usize); bins];
    for &i in points {
        let r = &mut rise[bin(i)];
        *r = (r.0.min(z(i)), r.1.max(z(i)), r.2 + 1);
    }
    let is_face: Vec<bool> = rise.iter().map(|r| r.1 - r.0 >= FACE_RISE).collect();
    let mut counts: Vec<f64> = (0..bins)
        .filter(|&b| is_face[b])
        .map(|b| rise[b].2 as f64)
        .collect();
    if counts.len() < MIN_BINS {
        return Vec::new();
    }
    let typical = median(&mut counts).unwrap_or(0.0);
    let Some(last) = (0..bins)
        .rev()
        .find(|&b| is_face[b] && TAIL * rise[b].2 as f64 >= typical)
    else {
        return Vec::new();
    };
    points
        .iter()
        .copied()
        .filter(|&i| is_face[bin(i)] && bin(i) <= last)
        .collect()
}

/// Whether most of `inliers` were seen from the side `line`'s normal
/// points to; None without any.
fn seen_from_front(input: &FitInput, line: &Line, inliers: &[u32]) -> Option<bool> {
    if inliers.is_empty() {
        return None;
    }
    let front = inliers
        .iter()
        .filter(|&&i| {
            let s = input.setups[input.setup_of[i as usize] as usize];
            line.dist([s[0], s[1]]) > 0.0
        })
        .count();
    Some(2 * front >= inliers.len())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::cells::into_cell_order;

    /// A wall on y = `far_offset` (of each point) from x = 3 to 8 seen
    /// only in a band under the ceiling (z 2.0 to 2.5, sparse), behind a
    /// well-seen stretch on y = 0 from x = 0 to 3 (the inliers); past it
    /// the floor along the line, and the face of a wall crossing it at
    /// x = 9. The wall on y = 0 grown there (noise 3 cm, band 9 cm): its
    /// inliers before and after, what it proposes, and the points.
    fn grown(far_offset: impl Fn(usize) -> f64) -> (Vec<u32>, Vec<u32>, Vec<Proposal>, FitInput) {
        let mut points = Vec::new();
        for i in 0..150 {
            for k in 0..50 {
                points.push([i as f64 * 0.02, 0.0, k as f64 * 0.05]);
            }
        }
        let near = points.len();
        for i in 0..100 {
            for k in 0..5 {
                points.push([
                    3.0 + i as f64 * 0.05,
                    far_offset(5 * i + k),
                    2.0 + k as f64 * 0.1,
                ]);
            }
        }
        for i in 0..75 {
            points.push([8.1 + i as f64 * 0.02, 0.01, 0.0]);
        }
        for k in 0..50 {
            points.push([9.0, 0.02, k as f64 * 0.05]);
        }
        let n = points.len();
        let input = FitInput {
            points,
            setup_of: vec![0; n],
            setups: vec![[4.0, -6.0, 1.5]],
        };
        // Cell order, with the stretch seen well marked by its heights.
        let input = into_cell_order(input, Params::default().cell);
        let inliers = (0..n as u32)
            .filter(|&i| {
                let p = input.points[i as usize];
                p[0] < 3.0 - 1e-9 && p[1] == 0.0
            })
            .collect::<Vec<_>>();
        assert_eq!(inliers.len(), near);
        let grid = Grid::build(&input.points, Params::default().cell);
        let params = Params {
            noise: 0.03,
            ..Params::default()
        };
        // The line's normal faces the setup (y < 0).
        let line = Line::from_angle(-std::f64::consts::FRAC_PI_2, 0.0);
        let mut after = inliers.clone();
        let onward = grow(&input, &grid, &params, &line, &mut after, 0.09);
        (inliers, after, onward, input)
    }

    fn reach(input: &FitInput, inliers: &[u32]) -> f64 {
        inliers
            .iter()
            .map(|&i| input.points[i as usize][0])
            .fold(f64::NEG_INFINITY, f64::max)
    }

    #[test]
    fn a_wall_runs_on_where_it_is_seen_only_under_the_ceiling_but_not_along_the_floor() {
        let (_, inliers, onward, input) = grown(|_| 0.0);
        assert!(onward.is_empty(), "{onward:?}");
        let to = reach(&input, &inliers);
        // On to the far stretch's end; not along the floor past it, nor
        // to the face of the wall across the line at x = 9.
        assert!((to - 7.95).abs() < 1e-6, "reaches x = {to}");
        assert_eq!(inliers.len(), 150 * 50 + 100 * 5);
    }

    #[test]
    fn a_stretch_off_the_line_is_proposed_not_taken() {
        // The far stretch 6 cm off the line: within the band, along its edge.
        let (before, after, onward, _) = grown(|_| 0.06);
        assert_eq!(after, before);
        let [(proposed, span)] = onward.as_slice() else {
            panic!("one proposal: {onward:?}");
        };
        // Through the stretch, over its face in the first step past the
        // wall's end.
        assert!((proposed.dist([5.0, 0.06]).abs()) < 0.005, "{proposed:?}");
        let xs = [proposed.at(span[0])[0], proposed.at(span[1])[0]];
        let (from, to) = (xs[0].min(xs[1]), xs[0].max(xs[1]));
        assert!((from - 3.0).abs() < 0.01 && to > 4.9, "{xs:?}");
    }

    #[test]
    fn foliage_along_the_line_past_the_end_is_neither_taken_nor_proposed() {
        // Spread evenly over the band, as a hedge's leaves are.
        let (before, after, onward, _) = grown(|k| ((k * 37) % 19) as f64 * 0.01 - 0.09);
        assert_eq!(after, before);
        assert!(onward.is_empty(), "{onward:?}");
    }
}
