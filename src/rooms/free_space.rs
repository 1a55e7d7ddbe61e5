//! Free space: the beams of one story, from the scanner to each return,
//! in plan. Where beams crossed, no wall stands.

use crate::fit::FitInput;

/// A beam must go on this far past a line to have crossed it, metres: a
/// return on a wall lies within a few noise sigmas of it.
const PAST: f64 = 0.1;

/// One beam: from the scanner to its return, with their heights.
#[derive(Debug, Clone, Copy)]
struct Beam {
    from: [f64; 3],
    to: [f64; 3],
}

pub struct Beams {
    beams: Vec<Beam>,
    /// The story's heights where a crossing counts.
    z: [f64; 2],
}

impl Beams {
    /// The beams ending within story `[floor, ceiling]` (a beam inside a
    /// building stays in the story it ends in), crossing where they are
    /// between the two.
    pub fn of_story(input: &FitInput, floor: f64, ceiling: f64) -> Beams {
        let beams = input
            .points
            .iter()
            .zip(&input.setup_of)
            .filter(|(p, _)| (floor..=ceiling + 0.1).contains(&p[2]))
            .filter_map(|(p, s)| {
                let from = *input.setups.get(*s as usize)?;
                Some(Beam { from, to: *p })
            })
            .collect();
        Beams {
            beams,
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
        for beam in &self.beams {
            let (f, t) = (beam.from, beam.to);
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
