//! Stray points are outliers, not crashes: a point at z = 1e12 (a
//! corrupted record, a unit mix-up) would otherwise size a height
//! histogram or a Hough accumulator by itself. Both methods fit only the
//! points within the scan's robust extent, and the plan counts the rest.

use std::borrow::Cow;

use rayon::prelude::*;

use super::FitInput;

/// The bulk of a scan lies between these quantiles of each axis.
const QUANTILE: f64 = 0.001;
/// Points up to the bulk's own span beyond it (and at least this far, m)
/// are still part of the scan: a tree across the street, a far facade.
const MIN_MARGIN: f64 = 10.0;
/// However spread the bulk, nothing farther than this from its median
/// on any axis is fitted, m: far beyond any site one scanner covers, and
/// small enough that every grid of the fit stays bounded.
const MAX_REACH: f64 = 2_000.0;
/// No coordinate beyond this is fitted, m: ten times any projected or
/// geocentric coordinate on Earth, and small enough that a 5 cm step
/// still changes it.
const MAX_COORDINATE: f64 = 1e8;
/// Quantiles are taken over at most this many points (a regular sample).
const SAMPLE: usize = 200_000;

/// The region of space that is fitted: `[lo, hi]` per axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    pub lo: [f64; 3],
    pub hi: [f64; 3],
}

impl Bounds {
    /// The robust extent of `points`, widened by its span and capped.
    pub fn of(points: &[[f64; 3]]) -> Bounds {
        let step = points.len().div_ceil(SAMPLE).max(1);
        // The axes apart, on every core.
        let axes: Vec<(f64, f64)> = (0..3)
            .into_par_iter()
            .map(|axis| {
                let mut v: Vec<f64> = points.iter().step_by(step).map(|p| p[axis]).collect();
                if v.is_empty() {
                    return (f64::NEG_INFINITY, f64::INFINITY);
                }
                // The median first: each quantile then lies on its side.
                let rank = |q: f64| ((v.len() - 1) as f64 * q).round() as usize;
                let (ka, km, kb) = (rank(QUANTILE), rank(0.5), rank(1.0 - QUANTILE));
                let (below, &mut m, above) = v.select_nth_unstable_by(km, f64::total_cmp);
                let a = if ka < km {
                    *below.select_nth_unstable_by(ka, f64::total_cmp).1
                } else {
                    m
                };
                let b = if kb > km {
                    *above.select_nth_unstable_by(kb - km - 1, f64::total_cmp).1
                } else {
                    m
                };
                let margin = (b - a).max(MIN_MARGIN);
                let m = m.clamp(-MAX_COORDINATE, MAX_COORDINATE);
                (
                    (a - margin).max(m - MAX_REACH).max(-MAX_COORDINATE),
                    (b + margin).min(m + MAX_REACH).min(MAX_COORDINATE),
                )
            })
            .collect();
        Bounds {
            lo: std::array::from_fn(|k| axes[k].0),
            hi: std::array::from_fn(|k| axes[k].1),
        }
    }

    pub fn contains(&self, p: &[f64; 3]) -> bool {
        (0..3).all(|k| p[k] >= self.lo[k] && p[k] <= self.hi[k])
    }
}

/// `input` without the points outside its robust extent, and how many
/// those were. Borrowed when there are none (the usual case).
pub fn without_outliers(input: &FitInput) -> (Cow<'_, FitInput>, u64) {
    let bounds = Bounds::of(&input.points);
    let outliers = input
        .points
        .par_iter()
        .filter(|p| !bounds.contains(p))
        .count();
    if outliers == 0 {
        return (Cow::Borrowed(input), 0);
    }
    tracing::warn!(
        "{outliers} points lie outside x {:.1}..{:.1}, y {:.1}..{:.1}, z {:.1}..{:.1}: \
         counted as outliers, not fitted",
        bounds.lo[0],
        bounds.hi[0],
        bounds.lo[1],
        bounds.hi[1],
        bounds.lo[2],
        bounds.hi[2]
    );
    let mut kept = FitInput {
        points: Vec::with_capacity(input.points.len() - outliers),
        setup_of: Vec::with_capacity(input.points.len() - outliers),
        setups: input.setups.clone(),
    };
    for (p, s) in input.points.iter().zip(&input.setup_of) {
        if bounds.contains(p) {
            kept.points.push(*p);
            kept.setup_of.push(*s);
        }
    }
    (Cow::Owned(kept), outliers as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input(points: Vec<[f64; 3]>) -> FitInput {
        FitInput {
            setup_of: vec![0; points.len()],
            points,
            setups: vec![[0.0; 3]],
        }
    }

    #[test]
    fn a_stray_point_far_above_is_an_outlier_and_the_scan_is_kept() {
        let mut pts: Vec<[f64; 3]> = (0..5000)
            .map(|i| {
                [
                    (i % 100) as f64 * 0.3,
                    (i / 100) as f64 * 0.2,
                    (i % 7) as f64,
                ]
            })
            .collect();
        pts.push([1.0, 2.0, 1e12]);
        pts.push([1e16, 2.0, 1.0]);
        let input = input(pts);
        let (kept, outliers) = without_outliers(&input);
        assert_eq!(outliers, 2);
        assert_eq!(kept.points.len(), 5000);
        assert_eq!(kept.setup_of.len(), 5000);
    }

    #[test]
    fn a_scan_without_strays_is_borrowed_untouched() {
        let input = input((0..100).map(|i| [i as f64, 0.0, 40.0 - i as f64]).collect());
        let (kept, outliers) = without_outliers(&input);
        assert_eq!(outliers, 0);
        assert!(matches!(kept, Cow::Borrowed(_)));
    }

    #[test]
    fn however_spread_the_points_the_fitted_region_is_capped() {
        let input = input((0..1000).map(|i| [i as f64 * 1e9, 0.0, 0.0]).collect());
        let b = Bounds::of(&input.points);
        assert!(b.hi[0] - b.lo[0] <= 2.0 * MAX_REACH);
    }
}
