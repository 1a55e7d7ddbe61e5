//! Free space: the beams of one story, from the scanner to each return,
//! in plan. Where beams crossed, no wall stands.

use geo::{Distance, Euclidean};
use rayon::prelude::*;

use crate::fit::FitInput;
use crate::fit::buckets::by_bucket;

/// A beam must go on this far past a line to have crossed it, metres: a
/// return on a wall lies within a few noise sigmas of it.
const PAST: f64 = 0.1;

/// The beams of one story: indices of their returns in the input (4 bytes
/// a beam, where the beam itself would be 48: a fit of millions of points
/// holds them for every story at once), setup by setup and bucketed by
/// azimuth from the scanner, so that a segment's crossings are sought
/// among the beams aimed at it only.
pub struct Beams<'a> {
    input: &'a FitInput,
    returns: Vec<u32>,
    /// Per setup with returns: where each azimuth bin's returns begin
    /// (`BINS + 1` offsets into `returns`).
    setups: Vec<(usize, Vec<usize>)>,
    /// The story's heights where a crossing counts.
    z: [f64; 2],
}

/// A tripod's legs spread about a metre: no wall stands closer than
/// this to the scanner's centre, metres.
const TRIPOD: f64 = 0.5;

/// A scanner looks along a line within this angle of it, radians: its
/// beams beside the line run 1.7 times as far along it as across (30°).
const ALONG: f64 = std::f64::consts::FRAC_PI_6;

/// Azimuth bins per setup: a tenth of a degree each, on average.
const BINS: usize = 3600;

/// The direction of `(dx, dy)` as a number in `[0, 4)` that grows with
/// its angle counterclockwise from +x (a quarter turn per unit): cheaper
/// than `atan2` over millions of returns, and in the same order.
fn pseudo_angle(dx: f64, dy: f64) -> f64 {
    let r = dy / (dx.abs() + dy.abs());
    if dx >= 0.0 {
        if dy >= 0.0 { r } else { 4.0 + r }
    } else {
        2.0 - r
    }
}

/// The bin of a pseudo-angle (a return at its scanner: bin 0).
fn bin(p: f64) -> usize {
    ((p / 4.0 * BINS as f64) as usize).min(BINS - 1)
}

impl<'a> Beams<'a> {
    /// The beams of each of `stories` (`[floor, ceiling]`), in one pass
    /// over the points: those ending within the story (a beam inside a
    /// building stays in the story it ends in), crossing where they are
    /// between its floor and ceiling.
    pub fn of_stories(input: &'a FitInput, stories: &[[f64; 2]]) -> Vec<Beams<'a>> {
        const CHUNK: usize = 1 << 16;
        // Per chunk of points (on every core) and story: `(setup and
        // bin, return)` in input order.
        let keyed: Vec<Vec<Vec<(u32, u32)>>> = input
            .points
            .par_chunks(CHUNK)
            .zip(input.setup_of.par_chunks(CHUNK))
            .enumerate()
            .map(|(c, (points, setup_of))| {
                let mut keyed = vec![Vec::new(); stories.len()];
                for (j, (p, &s)) in points.iter().zip(setup_of).enumerate() {
                    let Some(f) = input.setups.get(s as usize) else {
                        continue;
                    };
                    let mut key = None;
                    for (z, out) in stories.iter().zip(keyed.iter_mut()) {
                        if (z[0]..=z[1] + 0.1).contains(&p[2]) {
                            let key = *key.get_or_insert_with(|| {
                                let b = bin(pseudo_angle(p[0] - f[0], p[1] - f[1]));
                                s * BINS as u32 + b as u32
                            });
                            out.push((key, (c * CHUNK + j) as u32));
                        }
                    }
                }
                keyed
            })
            .collect();
        stories
            .par_iter()
            .enumerate()
            .map(|(k, z)| {
                // By setup and bin, each bin in input order.
                let of_story = keyed.iter().flat_map(|chunk| &chunk[k]);
                let (starts, returns) = by_bucket(
                    of_story,
                    input.setups.len() * BINS,
                    |k| k.0 as usize,
                    |k| k.1,
                );
                let setups = (0..input.setups.len())
                    .map(|s| (s, starts[s * BINS..=(s + 1) * BINS].to_vec()))
                    .filter(|(_, starts)| starts[0] < starts[BINS])
                    .collect();
                Beams {
                    input,
                    returns,
                    setups,
                    z: *z,
                }
            })
            .collect()
    }

    /// Whether a scanner of this story stood within [`TRIPOD`] of the
    /// segment `a`-`b`: its beams leave from it on every side and tell
    /// nothing of a line through it, and no wall stands where a tripod
    /// did.
    pub fn stood_near(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        let segment = geo::Line::new(
            geo::coord! { x: a[0], y: a[1] },
            geo::coord! { x: b[0], y: b[1] },
        );
        self.setups.iter().any(|(s, _)| {
            let f = self.input.setups[*s];
            (self.z[0]..=self.z[1]).contains(&f[2])
                && Euclidean.distance(&geo::Point::new(f[0], f[1]), &segment) < TRIPOD
        })
    }

    /// Whether a scanner whose beams reached this story looked along the
    /// segment `a`-`b`: its middle lies within [`ALONG`] of the segment's
    /// direction, seen from the scanner. Such beams run beside the line,
    /// and that none crossed it tells where their fan ends across it;
    /// beams that run into a line tell only how far they went.
    pub fn looked_along(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        let d = [b[0] - a[0], b[1] - a[1]];
        let m = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
        self.setups.iter().any(|(s, _)| {
            let f = self.input.setups[*s];
            let v = [m[0] - f[0], m[1] - f[1]];
            let cos = (d[0] * v[0] + d[1] * v[1]).abs() / (d[0].hypot(d[1]) * v[0].hypot(v[1]));
            cos >= ALONG.cos()
        })
    }

    /// The returns whose beams are aimed within the angle that `a`-`b`
    /// spans from each scanner (and the bins at its edges).
    fn aimed_at(&self, a: [f64; 2], b: [f64; 2]) -> impl Iterator<Item = u32> + '_ {
        self.setups.iter().flat_map(move |(s, starts)| {
            let f = self.input.setups[*s];
            let (fa, fb) = ([a[0] - f[0], a[1] - f[1]], [b[0] - f[0], b[1] - f[1]]);
            let cross = fa[0] * fb[1] - fa[1] * fb[0];
            let dot = fa[0] * fb[0] + fa[1] * fb[1];
            let (pa, pb) = (pseudo_angle(fa[0], fa[1]), pseudo_angle(fb[0], fb[1]));
            // Less than half a turn, counterclockwise from `from` to `to`.
            let (from, to) = if cross >= 0.0 { (pa, pb) } else { (pb, pa) };
            let (i, j) = (bin(from), bin(to));
            let all = [starts[0]..starts[BINS], 0..0];
            let half_turn =
                dot < 0.0 && cross.abs() <= 1e-6 * fa[0].hypot(fa[1]) * fb[0].hypot(fb[1]);
            let stretches = if half_turn || (j + BINS - i) % BINS + 3 >= BINS {
                // The scanner (nearly) on the segment: every beam.
                all
            } else {
                // One bin more each side, around the turn if need be.
                let (start, end) = ((i + BINS - 1) % BINS, (j + 1) % BINS);
                if start <= end {
                    [starts[start]..starts[end + 1], 0..0]
                } else {
                    [starts[start]..starts[BINS], starts[0]..starts[end + 1]]
                }
            };
            stretches.into_iter().flatten().map(|i| self.returns[i])
        })
    }

    /// Where beams cross the segment `a`-`b` at the story's heights:
    /// fractions along it, 0 at `a`.
    #[cfg(test)]
    pub fn crossings(&self, a: [f64; 2], b: [f64; 2]) -> Vec<f64> {
        self.crossings_until(a, b, |_| false)
    }

    /// [`Beams::crossings`], or some of them once `decided` says they
    /// settle the question (asked at 16, 32, 64, ... crossings): a
    /// segment through open street is crossed by millions of beams, and
    /// a few show it is open. `decided` must stay true as crossings are
    /// added.
    pub fn crossings_until(
        &self,
        a: [f64; 2],
        b: [f64; 2],
        mut decided: impl FnMut(&[f64]) -> bool,
    ) -> Vec<f64> {
        let mut found = Vec::new();
        let mut ask_at = 16;
        for k in self.aimed_at(a, b) {
            let Some(u) = self.crossing(k as usize, a, b) else {
                continue;
            };
            found.push(u);
            if found.len() == ask_at {
                if decided(&found) {
                    break;
                }
                ask_at *= 2;
            }
        }
        found
    }

    /// Where the beam to return `k` crosses `a`-`b`, if it does so at
    /// the story's heights.
    fn crossing(&self, k: usize, a: [f64; 2], b: [f64; 2]) -> Option<f64> {
        let (f, t) = (
            self.input.setups[self.input.setup_of[k] as usize],
            self.input.points[k],
        );
        if f[0].max(t[0]) < a[0].min(b[0])
            || f[0].min(t[0]) > a[0].max(b[0])
            || f[1].max(t[1]) < a[1].min(b[1])
            || f[1].min(t[1]) > a[1].max(b[1])
        {
            return None;
        }
        let d = [t[0] - f[0], t[1] - f[1]];
        // Along the beam (s) and along the segment (u).
        let (s, u) = super::shape::crossing([f[0], f[1]], d, a, b)?;
        // A beam ending on the wall (within noise) did not cross it: it
        // goes on `(1 - s) |d|` past it (compared squared, without a root).
        let beyond = 1.0 - s;
        if s < 0.0 || beyond < 0.0 || !(0.0..=1.0).contains(&u) {
            return None;
        }
        if beyond * beyond * (d[0] * d[0] + d[1] * d[1]) < PAST * PAST {
            return None;
        }
        let z = f[2] + s * (t[2] - f[2]);
        (self.z[0]..=self.z[1]).contains(&z).then_some(u)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn pseudo_angles_grow_with_the_angle() {
        let angles: Vec<f64> = (0..720)
            .map(|k| f64::from(k) * 0.5f64.to_radians())
            .collect();
        let p: Vec<f64> = angles
            .iter()
            .map(|t| pseudo_angle(t.cos(), t.sin()))
            .collect();
        assert!(p.windows(2).all(|w| w[0] < w[1]), "{p:?}");
        assert!(p[0] == 0.0 && p[719] < 4.0);
    }

    #[test]
    fn a_scanner_looks_along_the_lines_its_beams_run_beside_not_those_they_run_into() {
        // A tripod 10 m in front of a facade at y = 0: a partition's line
        // across the facade in front of it, and one 6 m aside, points at
        // it; the back wall's line runs across its beams.
        let input = FitInput {
            setups: vec![[8.0, -10.0, 1.5]],
            points: vec![[8.0, 8.0, 1.5]],
            setup_of: vec![0],
        };
        let beams = &Beams::of_stories(&input, &[[0.0, 3.0]])[0];
        assert!(beams.looked_along([8.0, 0.0], [8.0, 8.0]));
        assert!(beams.looked_along([14.0, 0.0], [14.0, 8.0]));
        assert!(!beams.looked_along([0.0, 8.0], [16.0, 8.0]));
        // 10 m aside, it is seen 36° off its direction: too far across.
        assert!(!beams.looked_along([18.0, 0.0], [18.0, 8.0]));
    }

    #[test]
    fn a_line_through_where_a_scanner_stood_on_the_story_is_not_free_space() {
        // The scanner's beams all leave from it: of a line through it
        // they tell nothing.
        let input = FitInput {
            setups: vec![[0.0, 0.0, 1.5], [20.0, 0.0, 4.5]],
            points: vec![[5.0, 1.0, 1.0], [25.0, 1.0, 4.0]],
            setup_of: vec![0, 1],
        };
        let beams = Beams::of_stories(&input, &[[0.0, 3.0]]).remove(0);
        assert!(beams.stood_near([0.0, -3.0], [0.0, 3.0]));
        assert!(beams.stood_near([0.3, -3.0], [0.3, 3.0]));
        assert!(!beams.stood_near([1.0, -3.0], [1.0, 3.0]));
        // The scanner of the story above stood on the same plan line.
        assert!(!beams.stood_near([20.0, -3.0], [20.0, 3.0]));
    }

    proptest! {
        #[test]
        fn the_azimuth_index_finds_the_crossings_of_every_beam(
            scanners in prop::collection::vec((-20.0..20.0f64, -20.0..20.0f64), 1..4),
            returns in prop::collection::vec(
                (-15.0..15.0f64, -15.0..15.0f64, 0.0..3.0f64, 0..4usize), 1..300),
            segments in prop::collection::vec(
                (-12.0..12.0f64, -12.0..12.0f64, -12.0..12.0f64, -12.0..12.0f64), 1..20),
        ) {
            let input = FitInput {
                setups: scanners.iter().map(|s| [s.0, s.1, 1.5]).collect(),
                points: returns.iter().map(|r| [r.0, r.1, r.2]).collect(),
                setup_of: returns.iter().map(|r| (r.3 % scanners.len()) as u32).collect(),
            };
            let beams = Beams::of_stories(&input, &[[0.0, 3.0]]).remove(0);
            for (ax, ay, bx, by) in segments {
                let (a, b) = ([ax, ay], [bx, by]);
                let mut found = beams.crossings(a, b);
                found.sort_by(f64::total_cmp);
                let mut every: Vec<f64> = beams
                    .returns
                    .iter()
                    .filter_map(|&k| beams.crossing(k as usize, a, b))
                    .collect();
                every.sort_by(f64::total_cmp);
                prop_assert_eq!(found, every);
            }
        }
    }
}
