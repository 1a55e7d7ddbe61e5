//! Refined lines whose inliers step from one offset to another along
//! them: a face and a recess behind part of it, which a Hough line at a
//! slant runs through and least squares keeps (the real room scan's
//! y = 3.13 m wall and its 12 cm recess, seen with 3 cm noise). Taken
//! apart at the step, each side refined on its own comes out straight.

use crate::fit::FitInput;
use crate::fit::line::Line;
use crate::fit::order_stats::{median, span};

/// Stretches along the line whose median offsets are compared.
const STRETCH: f64 = 0.5;
/// A stretch's median needs this many inliers.
const MIN_PER_STRETCH: usize = 20;
/// A wall's medians are taken over at most about this many of its
/// inliers, every k-th: a facade's million would be 8 MB at a refit's
/// peak of memory, and a median of tens of thousands a stretch is as
/// good.
const SAMPLE: usize = 100_000;
/// Each side of a step runs at least this far: a jamb or an end cap in
/// the band is no recess.
const MIN_SIDE: f64 = 1.0;
/// A step is at least this deep: recesses, pilasters and reveals are;
/// registration error between setups (a centimetre or two) and a bowed
/// wall are not.
const MIN_STEP: f64 = 0.05;

/// Whether two faces `depth` apart are a step, not one face within the
/// noise: twice the scan's sigma, and [`MIN_STEP`].
pub(super) fn is_step(depth: f64, sigma: f64) -> bool {
    depth >= (2.0 * sigma).max(MIN_STEP)
}

/// The two sides along `line` (positions along it) of where its inliers
/// step by more than twice the scan's sigma, and [`MIN_STEP`], from one
/// stretch to the next, with level stretches either side: a slant shows
/// as a steady drift, a step as a jump between two levels.
pub(super) fn sides(
    input: &FitInput,
    line: &Line,
    inliers: &[u32],
    sigma: f64,
) -> Option<[[f64; 2]; 2]> {
    let at = |i: u32| {
        let p = input.points[i as usize];
        (line.u([p[0], p[1]]), line.dist([p[0], p[1]]))
    };
    let (lo, hi) = span(inliers.iter().map(|&i| at(i).0));
    if hi - lo < 2.0 * MIN_SIDE {
        return None;
    }
    let n = ((hi - lo) / STRETCH) as usize + 1;
    let mut offsets: Vec<Vec<f64>> = vec![Vec::new(); n];
    let every = inliers.len().div_ceil(SAMPLE).max(1);
    for &i in inliers.iter().step_by(every) {
        let (u, d) = at(i);
        offsets[(((u - lo) / STRETCH) as usize).min(n - 1)].push(d);
    }
    let medians: Vec<Option<f64>> = offsets
        .into_iter()
        .map(|mut d| {
            if d.len() >= MIN_PER_STRETCH {
                median(&mut d)
            } else {
                None
            }
        })
        .collect();
    let jump = |k: usize| match (
        medians.get(k).copied().flatten(),
        medians.get(k + 1).copied().flatten(),
    ) {
        (Some(a), Some(b)) => Some((b - a).abs()),
        _ => None,
    };
    let (k, step) = (0..n.saturating_sub(1))
        .filter_map(|k| jump(k).map(|j| (k, j)))
        .max_by(|a, b| a.1.total_cmp(&b.1))?;
    let level = |j: Option<f64>| j.is_none_or(|j| j <= step / 3.0);
    let boundary = lo + (k + 1) as f64 * STRETCH;
    let sides_long = boundary - lo >= MIN_SIDE && hi - boundary >= MIN_SIDE;
    (is_step(step, sigma)
        && sides_long
        && level(k.checked_sub(1).and_then(jump))
        && level(jump(k + 1)))
    .then_some([[lo, boundary], [boundary, hi]])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Inliers along y = 0 from x = -3 to 3, their offsets `offset(x)`.
    fn along(offset: impl Fn(f64) -> f64) -> (FitInput, Vec<u32>) {
        let mut input = FitInput::default();
        for k in 0..3000 {
            let x = -3.0 + k as f64 * 0.002;
            // A little noise that repeats every 10 points.
            let noise = ((k % 10) as f64 - 4.5) * 0.004;
            input.points.push([x, offset(x) + noise, 1.0]);
            input.setup_of.push(0);
        }
        input.setups.push([0.0, -5.0, 1.5]);
        let n = input.points.len() as u32;
        (input, (0..n).collect())
    }

    #[test]
    fn a_face_and_a_recess_behind_it_are_two_sides_a_slant_or_a_small_step_is_none() {
        let line = Line::from_angle(std::f64::consts::FRAC_PI_2, 0.0);
        let sigma = 0.03;
        // A line at a slant through a face and a 12 cm recess from x = 0.5 on.
        let (input, inliers) = along(|x| 0.028 * x + if x > 0.5 { 0.12 } else { 0.0 } - 0.06);
        let found = sides(&input, &line, &inliers, sigma).expect("a step");
        let at = line.at(found[0][1]);
        assert!((at[0] - 0.5).abs() <= 0.5, "step at x = {}", at[0]);
        // The slant alone drifts, it does not step.
        let (input, inliers) = along(|x| 0.028 * x);
        assert_eq!(sides(&input, &line, &inliers, sigma), None);
        // Two setups' registration 2 cm apart is not a recess, even where
        // the noise is small.
        let (input, inliers) = along(|x| if x > 0.0 { 0.02 } else { 0.0 });
        assert_eq!(sides(&input, &line, &inliers, 0.005), None);
    }
}
