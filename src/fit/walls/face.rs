//! The line of a wall's face: least squares, or where another surface
//! shares the band, Theil–Sen through the medians of its half-metre
//! stretches.
//!
//! Least squares over the points lets the densest stretch (the one nearest
//! the scanner) and whatever shares the band there (a window's recess, a
//! cabinet) set the angle. On the real room's 10.7 m long walls that
//! turned the lines by 0.4 to 0.8°, their far ends 5 to 8 cm off the face,
//! by an amount that changed with the scan's orientation. In Theil–Sen
//! each stretch counts once, and a stretch that is mostly recess is an
//! outlier among the slopes. Where no stretch lies off the face, least
//! squares stands: where walls bow, taking Theil–Sen's line moved window
//! heads by centimetres (README, Accuracy).

use crate::fit::line::Line;
use crate::fit::order_stats::{median, weighted_median};

/// Length of a stretch along the wall.
const STRETCH: f64 = 0.5;

/// A stretch with fewer points has no median of its own.
const MIN_POINTS: usize = 8;

/// Points each stretch keeps at most for its median: a facade has a million
/// inliers, and a few hundred fix a median to a fraction of the noise.
const SAMPLES: usize = 256;

/// A stretch whose median lies this many sigmas of the scan's noise off
/// the face is of another surface (a recess, a cabinet).
const OTHER_SURFACE: f64 = 2.0;

/// The face line through `points`, oriented like `like`, and the points'
/// RMS distance to it: least squares, or Theil–Sen where a stretch lies
/// off it by more than [`OTHER_SURFACE`] times `noise`. Least squares
/// where fewer than three stretches have points enough.
pub(super) fn face_line(
    points: impl Iterator<Item = [f64; 2]> + Clone,
    like: &Line,
    noise: f64,
) -> Option<(Line, f64)> {
    let (ls, ls_rms) = Line::fit(points.clone(), like)?;
    let (mut lo, mut hi, mut n) = (f64::INFINITY, f64::NEG_INFINITY, 0usize);
    for p in points.clone() {
        let u = ls.u(p);
        (lo, hi, n) = (lo.min(u), hi.max(u), n + 1);
    }
    let stretches = ((hi - lo) / STRETCH) as usize + 1;
    if stretches < 3 {
        return Some((ls, ls_rms));
    }
    let knots = stretch_medians(points.clone(), &ls, lo, stretches, n);
    let Some((a, b)) = theil_sen(&knots) else {
        return Some((ls, ls_rms));
    };
    // Least squares is as good as any line through one surface's points
    // (a bowed wall's too, whose stretches' medians follow the bow): the
    // face line only where some stretch is of another surface.
    if !knots
        .iter()
        .any(|k| (k[1] - a - b * k[0]).abs() > OTHER_SURFACE * noise)
    {
        return Some((ls, ls_rms));
    }
    // n·p - d = a + b·u along the least squares line, so the face is
    // (n - b·t)·p = d + a.
    let (t, scale) = (ls.dir(), (1.0 + b * b).sqrt());
    let line = Line {
        n: [(ls.n[0] - b * t[0]) / scale, (ls.n[1] - b * t[1]) / scale],
        d: (ls.d + a) / scale,
    };
    let squares: f64 = points.map(|p| line.dist(p).powi(2)).sum();
    Some((line, (squares / n as f64).sqrt()))
}

/// (position along `ls`, median offset from it) of each stretch with
/// points enough, the points taken at a stride that leaves each stretch
/// about [`SAMPLES`].
fn stretch_medians(
    points: impl Iterator<Item = [f64; 2]>,
    ls: &Line,
    lo: f64,
    stretches: usize,
    n: usize,
) -> Vec<[f64; 2]> {
    let stride = (n / (stretches * SAMPLES)).max(1);
    let mut offsets: Vec<Vec<f64>> = vec![Vec::new(); stretches];
    let mut along = vec![0.0; stretches];
    for p in points.step_by(stride) {
        let u = ls.u(p);
        let k = (((u - lo) / STRETCH) as usize).min(stretches - 1);
        offsets[k].push(ls.dist(p));
        along[k] += u;
    }
    offsets
        .iter_mut()
        .zip(along)
        .filter(|(o, _)| o.len() >= MIN_POINTS)
        .filter_map(|(o, u)| {
            let u = u / o.len() as f64;
            median(o).map(|m| [u, m])
        })
        .collect()
}

/// Intercept and slope of `offset = a + b·u` through `knots`: the median
/// slope of the pairs at least half a stretch apart, each pair weighted by
/// how far apart it is (neighbours' slopes scatter most, and a sparse
/// wall's few stretches would let them decide), then the median
/// intercept. None with fewer than three knots.
fn theil_sen(knots: &[[f64; 2]]) -> Option<(f64, f64)> {
    if knots.len() < 3 {
        return None;
    }
    let mut slopes = Vec::with_capacity(knots.len() * (knots.len() - 1) / 2);
    for (i, p) in knots.iter().enumerate() {
        for q in &knots[i + 1..] {
            let du = (q[0] - p[0]).abs();
            if du >= 0.5 * STRETCH {
                slopes.push(((q[1] - p[1]) / (q[0] - p[0]), du));
            }
        }
    }
    let b = weighted_median(&mut slopes)?;
    let mut intercepts: Vec<f64> = knots.iter().map(|k| k[1] - b * k[0]).collect();
    Some((median(&mut intercepts)?, b))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points of a face `y = 0.01·x` from x = 0 to 10, 60 per 10 cm, with a
    /// ±1 cm spread.
    fn face() -> Vec<[f64; 2]> {
        (0..6000)
            .map(|k| {
                let x = k as f64 * 10.0 / 6000.0;
                [x, 0.01 * x + 0.01 * ((k * 7 % 13) as f64 / 6.0 - 1.0)]
            })
            .collect()
    }

    fn angle_deg(line: &Line) -> f64 {
        let t = line.dir();
        (t[1] / t[0]).atan().to_degrees()
    }

    const LIKE: Line = Line {
        n: [0.0, 1.0],
        d: 0.0,
    };

    #[test]
    fn a_plain_face_is_fitted_by_least_squares() {
        let pts = face();
        let ls = Line::fit(pts.iter().copied(), &LIKE);
        assert_eq!(face_line(pts.iter().copied(), &LIKE, 0.01), ls);
    }

    #[test]
    fn a_dense_recess_near_the_scanner_does_not_turn_the_face() {
        // 1.5 m of a window's recess 11 cm behind the face, ten times as
        // dense as the rest (it is nearest the scanner).
        let mut pts = face();
        for k in 0..9000 {
            let x = 1.0 + k as f64 * 1.5 / 9000.0;
            pts.push([
                x,
                0.01 * x + 0.11 + 0.01 * ((k * 5 % 11) as f64 / 5.0 - 1.0),
            ]);
        }
        let (ls, _) = Line::fit(pts.iter().copied(), &LIKE).unwrap();
        let (line, _) = face_line(pts.iter().copied(), &LIKE, 0.01).unwrap();
        let truth = 0.01_f64.atan().to_degrees();
        assert!((angle_deg(&ls) - truth).abs() > 0.2, "least squares turns");
        assert!(
            (angle_deg(&line) - truth).abs() < 0.05,
            "{}",
            angle_deg(&line)
        );
        assert!(line.dist([10.0, 0.1]).abs() < 0.01, "far end {line:?}");
    }

    #[test]
    fn a_face_of_two_stretches_is_fitted_by_least_squares() {
        let pts: Vec<[f64; 2]> = face().into_iter().filter(|p| p[0] < 0.9).collect();
        let ls = Line::fit(pts.iter().copied(), &LIKE);
        assert_eq!(face_line(pts.iter().copied(), &LIKE, 0.01), ls);
    }
}
