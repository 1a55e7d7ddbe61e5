//! Setups told by the order of a file's points, for files that record
//! none (PLY, XYZ, LAS, PTS). A terrestrial scanner sweeps column by
//! column: the returns of one column share an azimuth, so in plan they
//! lie on one ray from the scanner, and two consecutive returns span no
//! angle at it, whatever surfaces they lie on (the facade, then the back
//! wall through a window). Exports keep that order, one setup's returns
//! after another's. The plan position about which consecutive returns
//! span the least angle is where a setup stood; where it stops holding,
//! the next setup begins. A file in another order (sorted, shuffled,
//! cut into tiles) holds to no position, and tells nothing this way.
//!
//! Each pair of consecutive points gives one linear equation in the
//! position `s`: the cross product `(p - s) × (q - s)` vanishes, which is
//! `p × q + (q - p) × s = 0`. Divided by `|p - s| |q - s|` it is the angle
//! the pair spans at `s`: least squares on it, reweighted (Cauchy) so
//! that the pairs across a setup's end or a column's do not pull, from
//! where two pairs' lines meet that most pairs hold to.

use std::ops::Range;

use rayon::prelude::*;

use super::order_stats::median;
use super::where_scanned;

/// Consecutive points this far apart in plan, or farther, tell the
/// position: a pair closer than that (one above the other on a wall)
/// spans no angle anywhere.
const MIN_PAIR: f64 = 0.05;
/// Points are judged in chunks of at most this many, and at least a
/// 32nd of the file (but [`MIN_CHUNK`]): a setup of a 200 000-point scan
/// is a few of them, and so is one of four merged into 20 000 points.
const CHUNK: usize = 8192;
const MIN_CHUNK: usize = 2048;
/// A chunk with fewer telling pairs says nothing of its setup (a facade
/// seen square on, one return above the other), and goes with its
/// neighbours.
const MIN_TELLING: usize = 100;
/// The angle a pair may span at its setup's position and still be of it,
/// radians: [`NOISE_TO_TOLERANCE`] times the median its pairs span there
/// (the scanner's angular noise, 40 to 100 microradians for a survey
/// scanner, less in simulation), within these. A position off by a metre
/// puts a pair 20 cm long at 10 m 2 000 microradians off.
const MIN_TOLERANCE: f64 = 2e-4;
const MAX_TOLERANCE: f64 = 1e-3;
/// The median of a Gaussian's magnitude is 0.67 sigma: four times it is
/// 2.7 sigma, 99 % of a column's pairs.
const NOISE_TO_TOLERANCE: f64 = 4.0;
/// Of a chunk's telling pairs, at least this share hold to a setup's
/// position for the chunk to be of that setup; and of the file's, for the
/// file to be in scan order at all.
const HOLDING: f64 = 0.6;
/// Reweighted least-squares rounds.
const ROUNDS: usize = 6;

/// Setups told this near the origin (metres, in plan) agree with a
/// file's identity pose: an inside scan in its sensor's frame.
pub const ORIGIN_AGREES: f64 = 1.0;

/// Whether any of `found` stood away from the origin: a file whose poses
/// are all the identity had its points placed already.
pub fn away_from_origin(found: &[OrderedSetup]) -> bool {
    found.iter().any(|s| s.at[0].hypot(s.at[1]) > ORIGIN_AGREES)
}

/// One setup's stretch of the points, and where it stood.
#[derive(Debug, Clone, PartialEq)]
pub struct OrderedSetup {
    pub points: Range<usize>,
    pub at: [f64; 3],
}

/// The setups of `points` if they are in scan order, in file order, each
/// with where it stood: in plan by its pairs, its height by its columns
/// ([`height`]), else by its ground's falloff; `None` where no position
/// holds their order.
pub fn setups(points: &[[f64; 3]]) -> Option<Vec<OrderedSetup>> {
    let in_plan = in_plan(points)?;
    Some(
        in_plan
            .into_par_iter()
            .map(
                |InPlan {
                     points: range,
                     at: [x, y],
                     ..
                 }| {
                    let own = &points[range.clone()];
                    let z = height(own, [x, y])
                        .or_else(|| where_scanned::height_at(own, [x, y]))
                        .or_else(|| where_scanned::height_at(points, [x, y]))
                        .unwrap_or(0.0);
                    OrderedSetup {
                        points: range,
                        at: [x, y, z],
                    }
                },
            )
            .collect(),
    )
}

/// One setup's stretch of the points, where in plan it stood, and the
/// angle its pairs may span there.
struct InPlan {
    points: Range<usize>,
    at: [f64; 2],
    tolerance: f64,
}

/// [`setups`] in plan.
fn in_plan(points: &[[f64; 3]]) -> Option<Vec<InPlan>> {
    let pairs = Pairs::of(points);
    // Each chunk's own position, where it holds the chunk (on every
    // core). A chunk that tells too little, or that no one position holds
    // (where one setup ends and the next begins; the first columns of a
    // sweep, a few degrees of facade, fix no position along their rays),
    // lies between setups.
    let size = (points.len() / 32).clamp(MIN_CHUNK, CHUNK);
    let told: Vec<InPlan> = (0..points.len().div_ceil(size))
        .into_par_iter()
        .filter_map(|c| {
            let chunk = c * size..((c + 1) * size).min(points.len());
            let fix = pairs.fix(chunk, None, 1)?;
            (pairs.holding(fix.points.clone(), fix.at, 1, fix.tolerance) >= HOLDING).then_some(fix)
        })
        .collect();
    // Consecutive told chunks are one setup's where the position of the
    // one before holds the next.
    let same: Vec<bool> = told
        .par_windows(2)
        .map(|w| {
            let tolerance = w[0].tolerance.max(w[1].tolerance);
            pairs.holding(w[1].points.clone(), w[0].at, 1, tolerance) >= HOLDING
        })
        .collect();
    let mut found: Vec<InPlan> = Vec::new();
    for (k, chunk) in told.into_iter().enumerate() {
        match found.last_mut() {
            // Or where it stood about where the one before did (angular
            // noise near the tolerance leaves less than HOLDING held).
            Some(last) if same[k - 1] || square(last.at, chunk.at) <= SAME_PLACE.powi(2) => {
                last.points.end = chunk.points.end;
            }
            _ => found.push(chunk),
        }
    }
    // Each fitted on all its chunks (a sample of their pairs); where one
    // ends and the next begins, between their told chunks (and a chunk
    // into each), is the pair where one position stops holding and the
    // other starts.
    for s in &mut found {
        let stride = s.points.len().div_ceil(MAX_FIT_POINTS);
        *s = pairs.fix(s.points.clone(), Some(s.at), stride)?;
    }
    let ends: Vec<usize> = found
        .windows(2)
        .map(|w| {
            let window = w[0].points.end.saturating_sub(size).max(w[0].points.start)
                ..(w[1].points.start + size).min(w[1].points.end);
            let tolerance = w[0].tolerance.max(w[1].tolerance);
            pairs.boundary(window, w[0].at, w[1].at, tolerance)
        })
        .collect();
    let starts = std::iter::once(0).chain(ends.iter().copied());
    let ends = ends.iter().copied().chain(std::iter::once(points.len()));
    for (s, (start, end)) in found.iter_mut().zip(starts.zip(ends)) {
        s.points = start..end;
    }
    found.retain(|s| !s.points.is_empty());
    // In scan order, most telling pairs hold to their setup.
    let held = found.iter().all(|s| {
        let stride = s.points.len().div_ceil(MAX_FIT_POINTS);
        pairs.holding(s.points.clone(), s.at, stride, s.tolerance) >= HOLDING
    });
    (!found.is_empty() && held).then_some(found)
}

/// Consecutive chunks told this close, metres, are of one setup.
const SAME_PLACE: f64 = 0.25;

/// A setup's position is fitted, and the file judged in scan order, on
/// the pairs of at most about this many of its points, every so many.
const MAX_FIT_POINTS: usize = 100_000;

/// How high a setup that stood at plan position `at` stood, told by its
/// own `points` in scan order: the rows of a column are one elevation
/// step apart, so consecutive returns of a column step by one angle seen
/// from the scanner's height (range noise and mixed pixels lie along the
/// beam and change no angle), by a multiple of it where returns are
/// missing. The height at which they step most evenly: the least median
/// deviation of each pair's step from the median step, relative to it.
pub fn height(points: &[[f64; 3]], at: [f64; 2]) -> Option<f64> {
    // Each pair of a column as (range in plan, height) of both returns.
    let pairs: Vec<[[f64; 2]; 2]> = points
        .windows(2)
        .step_by((points.len() / MAX_HEIGHT_PAIRS).max(1))
        .filter(|w| {
            let (p, q) = ([w[0][0], w[0][1]], [w[1][0], w[1][1]]);
            spanned(p, q, at).abs() <= MAX_TOLERANCE && (w[1][2] - w[0][2]).abs() > 1e-4
        })
        .map(|w| [w[0], w[1]].map(|p| [square([p[0], p[1]], at).sqrt(), p[2]]))
        .collect();
    if pairs.len() < MIN_TELLING {
        return None;
    }
    let mut z: Vec<f64> = pairs.iter().map(|[p, _]| p[1]).collect();
    let k = z.len() / 50;
    let (_, &mut low, _) = z.select_nth_unstable_by(k, f64::total_cmp);
    let unevenness = |h: f64| {
        let elevation = |[r, z]: [f64; 2]| (z - h).atan2(r);
        let mut steps: Vec<f64> = pairs
            .iter()
            .map(|&[p, q]| elevation(q) - elevation(p))
            .collect();
        let typical = median(&mut steps).filter(|t| t.abs() >= 1e-9)?;
        let mut off: Vec<f64> = steps.iter().map(|s| (s / typical - 1.0).abs()).collect();
        median(&mut off)
    };
    // On a grid, finer about the best (on every core).
    let best_of = |from: f64, step: f64, n: usize| {
        (0..=n)
            .into_par_iter()
            .filter_map(|i| {
                let h = from + i as f64 * step;
                unevenness(h).map(|u| (u, h))
            })
            .min_by(|a, b| a.0.total_cmp(&b.0))
    };
    let mut best = best_of(
        low + HEIGHTS[0],
        0.1,
        ((HEIGHTS[1] - HEIGHTS[0]) / 0.1) as usize,
    )?;
    for step in [0.01, 0.001] {
        best = best_of(best.1 - 10.0 * step, step, 20).unwrap_or(best);
    }
    Some(best.1)
}

/// At most this many pairs tell a setup's height.
const MAX_HEIGHT_PAIRS: usize = 3_000;
/// A scanner's centre stands this high over the lowest of its returns
/// (its 2nd percentile), metres: a tripod on the ground, or a scanner on
/// a roof or a mast above a street.
const HEIGHTS: [f64; 2] = [0.3, 6.0];

/// The consecutive pairs of the points, in plan, relative to the first
/// point (coordinates of a national grid would cancel in the products).
struct Pairs<'p> {
    points: &'p [[f64; 3]],
    origin: [f64; 2],
}

impl<'p> Pairs<'p> {
    fn of(points: &'p [[f64; 3]]) -> Pairs<'p> {
        let origin = points.first().map_or([0.0; 2], |p| [p[0], p[1]]);
        Pairs { points, origin }
    }

    /// The pairs `(k, k + 1)` within `range` that tell a position, each
    /// with `k + 1`, of every `stride`-th `k`.
    fn indexed(
        &self,
        range: Range<usize>,
        stride: usize,
    ) -> impl Iterator<Item = (usize, [f64; 2], [f64; 2])> + '_ {
        let end = range.end.min(self.points.len());
        let at = |k: usize| {
            let p = self.points[k];
            [p[0] - self.origin[0], p[1] - self.origin[1]]
        };
        (range.start..end.saturating_sub(1))
            .step_by(stride.max(1))
            .map(move |k| (k + 1, at(k), at(k + 1)))
            .filter(|&(_, p, q)| square(p, q) >= MIN_PAIR * MIN_PAIR)
    }

    /// The pairs within `range` that tell a position, of every
    /// `stride`-th point.
    fn telling(
        &self,
        range: Range<usize>,
        stride: usize,
    ) -> impl Iterator<Item = ([f64; 2], [f64; 2])> + '_ {
        self.indexed(range, stride).map(|(_, p, q)| (p, q))
    }

    /// The setup of the pairs in `range`: its [`Pairs::position`], and the
    /// tolerance their median angle there sets.
    fn fix(&self, range: Range<usize>, start: Option<[f64; 2]>, stride: usize) -> Option<InPlan> {
        let at = self.position(range.clone(), start, stride)?;
        let s = self.local(at);
        let mut spans: Vec<f64> = self
            .telling(range.clone(), stride)
            .filter(|&(p, q)| telling_at(p, q, s, MIN_TOLERANCE))
            .map(|(p, q)| spanned(p, q, s).abs())
            .collect();
        let noise = median(&mut spans)?;
        Some(InPlan {
            points: range,
            at,
            tolerance: (NOISE_TO_TOLERANCE * noise).clamp(MIN_TOLERANCE, MAX_TOLERANCE),
        })
    }

    /// The share of the telling pairs in `range` that span less than
    /// `tolerance` at `at` (in the file's frame), of those [`telling_at`]
    /// it (the parallel lines of points sorted along x meet a kilometre
    /// off, where all would hold). With fewer than [`MIN_TELLING`] of
    /// them, nothing holds.
    fn holding(&self, range: Range<usize>, at: [f64; 2], stride: usize, tolerance: f64) -> f64 {
        let s = self.local(at);
        let (mut n, mut held) = (0usize, 0usize);
        for (p, q) in self.telling(range, stride) {
            if !telling_at(p, q, s, tolerance) {
                continue;
            }
            n += 1;
            held += usize::from(spanned(p, q, s).abs() <= tolerance);
        }
        if n < MIN_TELLING {
            0.0
        } else {
            held as f64 / n as f64
        }
    }

    /// Where the pairs in `range` span the least angle, from `start` (or
    /// from the [`hypothesis`] they hold to best).
    fn position(
        &self,
        range: Range<usize>,
        start: Option<[f64; 2]>,
        stride: usize,
    ) -> Option<[f64; 2]> {
        let pairs: Vec<_> = self.telling(range, stride).collect();
        if pairs.len() < MIN_TELLING {
            return start;
        }
        let mut s = match start {
            Some(at) => self.local(at),
            None => hypothesis(&pairs)?,
        };
        let mut spans = Vec::with_capacity(pairs.len());
        let mut sizes = Vec::with_capacity(pairs.len());
        for _ in 0..ROUNDS {
            // Each pair's angle at s, and its ranges' product.
            spans.clear();
            sizes.clear();
            for &(p, q) in &pairs {
                let size = (square(p, s) * square(q, s)).sqrt().max(1e-12);
                sizes.push(size);
                spans.push(cross(p, q, s) / size);
            }
            let mut magnitudes: Vec<f64> = spans.iter().map(|a| a.abs()).collect();
            let scale = (1.5 * median(&mut magnitudes)?).max(0.1 * MIN_TOLERANCE);
            s = solve(
                pairs
                    .iter()
                    .zip(spans.iter().zip(&sizes))
                    .map(|(&(p, q), (a, size))| {
                        let cauchy = 1.0 / (1.0 + (a / scale).powi(2));
                        (p, q, cauchy.sqrt() / size)
                    }),
            )?;
        }
        Some([s[0] + self.origin[0], s[1] + self.origin[1]])
    }

    /// Where in `window` setup `a`'s points end and `b`'s begin: the
    /// index before which most telling pairs hold to `a`, and from which
    /// to `b`.
    fn boundary(&self, window: Range<usize>, a: [f64; 2], b: [f64; 2], tolerance: f64) -> usize {
        let (a, b) = (self.local(a), self.local(b));
        // The misfits to `b` before the boundary and to `a` after it, less
        // those of all to `b`: moving the boundary past a pair makes it `a`'s.
        let (mut cost, mut best) = (0i64, (0i64, window.start));
        for (next, p, q) in self.indexed(window, 1) {
            let off = |s| i64::from(spanned(p, q, s).abs() > tolerance);
            cost += off(a) - off(b);
            if cost < best.0 {
                best = (cost, next);
            }
        }
        best.1
    }

    fn local(&self, at: [f64; 2]) -> [f64; 2] {
        [at[0] - self.origin[0], at[1] - self.origin[1]]
    }
}

/// Where the lines of two pairs of `pairs` meet, of [`HYPOTHESES`] such
/// couples, the one the most pairs hold to: a start for the reweighted
/// fit that the pairs across columns do not pull. Those run along the
/// facade from one column's top to the next one's foot, all on one line:
/// where few rows make a column (a coarse scan, no ground), they are a
/// tenth of the telling pairs or more, and plain least squares ends on
/// their line.
fn hypothesis(pairs: &[([f64; 2], [f64; 2])]) -> Option<[f64; 2]> {
    let n = pairs.len();
    let judged: Vec<_> = pairs.iter().step_by(n.div_ceil(JUDGED)).copied().collect();
    let held = |s: [f64; 2]| {
        judged
            .iter()
            .filter(|&&(p, q)| {
                telling_at(p, q, s, MIN_TOLERANCE) && spanned(p, q, s).abs() <= MIN_TOLERANCE
            })
            .count()
    };
    (0..HYPOTHESES)
        .filter_map(|t| {
            let i = t * n / HYPOTHESES;
            let j = (i + n / 2) % n;
            solve([pairs[i], pairs[j]].into_iter().map(|(p, q)| (p, q, 1.0)))
        })
        .max_by_key(|&s| held(s))
}

/// Couples of pairs tried for a start.
const HYPOTHESES: usize = 64;
/// Pairs each couple's meeting point is judged on.
const JUDGED: usize = 256;

/// Whether the pair `p`, `q` would span ten times `tolerance` at `s` were
/// `s` off its line by its own length: seen from far enough, every pair
/// spans nothing.
fn telling_at(p: [f64; 2], q: [f64; 2], s: [f64; 2], tolerance: f64) -> bool {
    square(p, q) >= (10.0 * tolerance).powi(2) * square(p, s)
}

/// The square of the distance from `p` to `s` (no `hypot`: these are
/// metres, millions of them).
fn square(p: [f64; 2], s: [f64; 2]) -> f64 {
    (p[0] - s[0]).powi(2) + (p[1] - s[1]).powi(2)
}

/// `(p - s) × (q - s)`.
fn cross(p: [f64; 2], q: [f64; 2], s: [f64; 2]) -> f64 {
    (p[0] - s[0]) * (q[1] - s[1]) - (p[1] - s[1]) * (q[0] - s[0])
}

/// The angle the pair `p`, `q` spans at `s`, radians (signed, small).
fn spanned(p: [f64; 2], q: [f64; 2], s: [f64; 2]) -> f64 {
    cross(p, q, s) / (square(p, s) * square(q, s)).sqrt().max(1e-12)
}

/// The position `s` that makes `w (p × q + (q - p) × s)` least in
/// squares over the weighted pairs.
fn solve(pairs: impl Iterator<Item = ([f64; 2], [f64; 2], f64)>) -> Option<[f64; 2]> {
    let (mut m, mut r) = (nalgebra::Matrix2::zeros(), nalgebra::Vector2::zeros());
    for (p, q, w) in pairs {
        let d = [q[0] - p[0], q[1] - p[1]];
        // (q - p) × s = d_x s_y - d_y s_x.
        let row = nalgebra::Vector2::new(-d[1], d[0]) * w;
        let rhs = -(p[0] * q[1] - p[1] * q[0]) * w;
        m += row * row.transpose();
        r += row * rhs;
    }
    let s = m.cholesky()?.solve(&r);
    s.iter().all(|v| v.is_finite()).then_some([s[0], s[1]])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A scanner at `at`, 1.6 m up, sweeping column by column (0.25°
    /// steps over 120°, facing +y) down to the ground and up a facade
    /// 12 m ahead: its returns in scan order.
    fn swept_from(at: [f64; 2]) -> Vec<[f64; 3]> {
        let mut points = Vec::new();
        for a in 0..480 {
            let azimuth = (30.0 + 0.25 * f64::from(a)).to_radians();
            let (c, s) = (azimuth.cos(), azimuth.sin());
            let facade = 12.0 / s;
            for e in 0..120 {
                let elevation = (-30.0 + 0.5 * f64::from(e)).to_radians();
                let ground = if elevation < 0.0 {
                    1.6 / -elevation.tan()
                } else {
                    f64::INFINITY
                };
                let r = ground.min(facade);
                let z = (1.6 + r * elevation.tan()).max(0.0);
                if r * elevation.cos() > 40.0 {
                    continue;
                }
                points.push([at[0] + r * c, at[1] + r * s, z]);
            }
        }
        points
    }

    /// Where the one setup of `points` was told to stand.
    fn told_one(points: &[[f64; 3]]) -> [f64; 3] {
        let found = setups(points).expect("in scan order");
        assert_eq!(found.len(), 1, "{found:?}");
        found[0].at
    }

    #[test]
    fn one_setup_in_scan_order_is_told_where_it_stood() {
        let at = told_one(&swept_from([3.0, -12.0]));
        assert!((at[0] - 3.0).hypot(at[1] + 12.0) < 0.01, "{at:?}");
        assert!((at[2] - 1.6).abs() < 0.01, "{at:?}");
    }

    #[test]
    fn range_noise_lies_along_the_beam_and_moves_neither_position_nor_height() {
        let at = [3.0, -12.0];
        let centre = [at[0], at[1], 1.6];
        // Each return 0 to 3 cm nearer or farther along its beam.
        let noisy: Vec<[f64; 3]> = swept_from(at)
            .iter()
            .enumerate()
            .map(|(k, p)| {
                let r = (0..3)
                    .map(|i| (p[i] - centre[i]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                let grow = 1.0 + ((k * 7919) % 61) as f64 / 1000.0 / r.max(1.0) - 0.03 / r.max(1.0);
                std::array::from_fn(|i| centre[i] + (p[i] - centre[i]) * grow)
            })
            .collect();
        let told = told_one(&noisy);
        assert!((told[0] - 3.0).hypot(told[1] + 12.0) < 0.01, "{told:?}");
        assert!((told[2] - 1.6).abs() < 0.01, "{told:?}");
    }

    #[test]
    fn a_survey_scanners_angular_noise_still_tells_where_it_stood() {
        let at = [3.0, -12.0];
        // Each return turned about the scanner by up to ±170 µrad (a
        // spread of 100 µrad), a fixed pattern.
        let jittered: Vec<[f64; 3]> = swept_from(at)
            .iter()
            .enumerate()
            .map(|(k, p)| {
                let turn = (((k * 7919) % 101) as f64 - 50.0) * 3.4e-6;
                let (dx, dy) = (p[0] - at[0], p[1] - at[1]);
                let (c, s) = (turn.cos(), turn.sin());
                [at[0] + c * dx - s * dy, at[1] + s * dx + c * dy, p[2]]
            })
            .collect();
        let told = told_one(&jittered);
        assert!((told[0] - 3.0).hypot(told[1] + 12.0) < 0.02, "{told:?}");
    }

    #[test]
    fn setups_merged_one_after_another_are_told_apart_where_they_meet() {
        let (a, b) = (swept_from([0.0, 0.0]), swept_from([9.0, 2.0]));
        let points: Vec<[f64; 3]> = a.iter().chain(&b).copied().collect();
        let found = setups(&points).expect("in scan order");
        assert_eq!(found.len(), 2, "{found:?}");
        assert!((found[0].at[0]).hypot(found[0].at[1]) < 0.01, "{found:?}");
        assert!(
            (found[1].at[0] - 9.0).hypot(found[1].at[1] - 2.0) < 0.01,
            "{found:?}"
        );
        // Within a column of where they meet.
        assert!(found[0].points.end.abs_diff(a.len()) <= 120, "{found:?}");
        assert_eq!(found[1].points.end, points.len());
    }

    #[test]
    fn points_in_another_order_tell_no_setup() {
        let mut points = swept_from([0.0, 0.0]);
        // A fixed shuffle.
        let n = points.len();
        for k in 0..n {
            points.swap(k, (k * 7919 + 13) % n);
        }
        assert_eq!(setups(&points), None);
    }
}
