//! Free space: the beams of one story, from the scanner to each return,
//! in plan. Where beams crossed, no wall stands.

use crate::fit::FitInput;

/// A beam must go on this far past a line to have crossed it, metres: a
/// return on a wall lies within a few noise sigmas of it.
const PAST: f64 = 0.1;

/// The beams of one story: indices of its returns in the input (4 bytes
/// a beam, where the beam itself would be 48: a fit of millions of
/// points holds them for every story at once).
pub struct Beams<'a> {
    input: &'a FitInput,
    returns: Vec<u32>,
    /// The story's heights where a crossing counts.
    z: [f64; 2],
}

impl<'a> Beams<'a> {
    /// The beams ending within story `[floor, ceiling]` (a beam inside a
    /// building stays in the story it ends in), crossing where they are
    /// between the two.
    pub fn of_story(input: &'a FitInput, floor: f64, ceiling: f64) -> Beams<'a> {
        let returns = input
            .points
            .iter()
            .zip(&input.setup_of)
            .enumerate()
            .filter(|(_, (p, s))| {
                (floor..=ceiling + 0.1).contains(&p[2]) && (**s as usize) < input.setups.len()
            })
            .map(|(k, _)| k as u32)
            .collect();
        Beams {
            input,
            returns,
            z: [floor, ceiling],
        }
    }

    /// Where beams cross the segment `a`-`b` at the story's heights:
    /// fractions along it, 0 at `a`.
    pub fn crossings(&self, a: [f64; 2], b: [f64; 2]) -> Vec<f64> {
        let (lo, hi) = (
            [a[0].min(b[0]), a[1].min(b[1])],
            [a[0].max(b[0]), a[1].max(b[1])],
        );
        let e = [b[0] - a[0], b[1] - a[1]];
        let mut out = Vec::new();
        for &k in &self.returns {
            let k = k as usize;
            let (f, t) = (
                self.input.setups[self.input.setup_of[k] as usize],
                self.input.points[k],
            );
            if f[0].max(t[0]) < lo[0]
                || f[0].min(t[0]) > hi[0]
                || f[1].max(t[1]) < lo[1]
                || f[1].min(t[1]) > hi[1]
            {
                continue;
            }
            let d = [t[0] - f[0], t[1] - f[1]];
            let denom = d[0] * e[1] - d[1] * e[0];
            if denom.abs() < 1e-12 {
                continue;
            }
            let w = [a[0] - f[0], a[1] - f[1]];
            // Along the beam (s) and along the segment (u).
            let s = (w[0] * e[1] - w[1] * e[0]) / denom;
            let u = (w[0] * d[1] - w[1] * d[0]) / denom;
            // A beam ending on the wall (within noise) did not cross it.
            let beyond = (1.0 - s) * d[0].hypot(d[1]);
            if s < 0.0 || beyond < PAST || !(0.0..=1.0).contains(&u) {
                continue;
            }
            let z = f[2] + s * (t[2] - f[2]);
            if (self.z[0]..=self.z[1]).contains(&z) {
                out.push(u);
            }
        }
        out
    }
}
