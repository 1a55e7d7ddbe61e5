//! Where a scanner stood, told by its points when the file does not say
//! (PLY, PCD without a viewpoint, PTS, XYZ, CSV). A terrestrial scanner
//! steps its beam by fixed angles, so the ground it sees is sampled ever
//! more sparsely away from it: at a range `r` on flat ground, from a
//! height `h`, a square metre holds `k h / (r (r² + h²))` returns (the
//! ring's circumference times the radial spacing of one elevation step).
//! The position whose falloff fits the ground's density best, in
//! log-density (the mean deviation from the median: kerbs, cars and the
//! blind circle under the scanner stray), is where it stood, whatever its
//! field of view. Several setups merged into one file are told as one
//! place among them, often a poor one: such files need `--scanner`.

use super::order_stats::{median, span};

/// Ground cells, metres.
const CELL: f64 = 1.0;
/// The ground: returns this far above the lowest (its 2nd percentile).
const GROUND_BAND: f64 = 0.4;
/// A cell with fewer returns says too little of the density (its count's
/// Poisson noise; far out, only cells that hold more than the ground, a
/// kerb or a car's foot, would be left).
const MIN_COUNT: u32 = 10;
/// Scanner heights above the ground tried, metres: tripods stand 1.2 to
/// 2 m tall.
const HEIGHTS: [f64; 5] = [1.2, 1.4, 1.6, 1.8, 2.0];
/// Fewer ground cells than this tell no position.
const MIN_CELLS: usize = 50;
/// At most this many cells are fitted, and the coarse grid has at most
/// this many steps each way: a site of a square kilometre costs what a
/// street does.
const MAX_CELLS: usize = 5000;
const COARSE_STEPS: f64 = 100.0;

/// Where the scanner of `points` stood, `[x, y, z]`, if the ground they
/// show tells it (setups merged into one file: one place among them).
pub fn estimated(points: &[[f64; 3]]) -> Option<[f64; 3]> {
    let (ground, cells) = ground_cells(points)?;
    let (lo, hi) = bounds(&cells);
    // Coarse over the ground's extent and as far again as a scanner stands
    // off its ground, at a tripod's usual height, then finer about the
    // best, at every height.
    let m = GROUND_NEAR;
    let (lo, hi) = ([lo[0] - m, lo[1] - m], [hi[0] + m, hi[1] + m]);
    let coarse = ((hi[0] - lo[0]).max(hi[1] - lo[1]) / COARSE_STEPS).max(2.0);
    let mut best = search(&cells, lo, hi, coarse, &[TRIPOD])?;
    for (step, reach) in [(0.5, coarse), (0.1, 0.5)] {
        let [x, y] = best.0;
        best = search(
            &cells,
            [x - reach, y - reach],
            [x + reach, y + reach],
            step,
            &HEIGHTS,
        )?;
    }
    let ([x, y], h) = best;
    Some([x, y, ground_z_near(&ground, [x, y])? + h])
}

/// How high a scanner that stood at plan position `at` stood, told by
/// the falloff of the ground `points` show (a setup found by the order
/// of its points, [`super::scan_order`], knows where in plan it stood).
/// Where the ground tells no height, a tripod's usual one is taken.
pub fn height_at(points: &[[f64; 3]], at: [f64; 2]) -> Option<f64> {
    let ground = ground(points)?;
    let h = thinned(density(&ground))
        .and_then(|cells| search(&cells, at, at, 1.0, &HEIGHTS))
        .map_or(TRIPOD, |(_, h)| h);
    let z = ground_z_near(&ground, at)
        .or_else(|| median(&mut ground.iter().map(|p| p[2]).collect::<Vec<_>>()))?;
    Some(z + h)
}

/// A tripod's usual height, metres.
const TRIPOD: f64 = 1.6;

/// The ground's returns and its cells ([`thinned`]).
fn ground_cells(points: &[[f64; 3]]) -> Option<(Vec<[f64; 3]>, Vec<Cell>)> {
    let ground = ground(points)?;
    let cells = thinned(density(&ground))?;
    Some((ground, cells))
}

/// At most [`MAX_CELLS`] of `cells`, a large site's every so many (the
/// falloff is smooth); `None` with fewer than [`MIN_CELLS`].
fn thinned(cells: Vec<Cell>) -> Option<Vec<Cell>> {
    if cells.len() < MIN_CELLS {
        return None;
    }
    let every = cells.len().div_ceil(MAX_CELLS);
    Some(cells.into_iter().step_by(every).collect())
}

/// A scanner stands at most this far off the ground it saw, metres: the
/// inner edge of its view of the ground (20 degrees down from 1.6 m is
/// 4.4 m off), with no ground behind it outside its field of view.
const GROUND_NEAR: f64 = 6.0;

/// The cells' centres' extent: `(lo, hi)`.
fn bounds(cells: &[Cell]) -> ([f64; 2], [f64; 2]) {
    let (x, y) = (
        span(cells.iter().map(|c| c.0[0])),
        span(cells.iter().map(|c| c.0[1])),
    );
    ([x.0, y.0], [x.1, y.1])
}

/// The returns on the ground: within [`GROUND_BAND`] of the lowest.
fn ground(points: &[[f64; 3]]) -> Option<Vec<[f64; 3]>> {
    if points.is_empty() {
        return None;
    }
    let mut z: Vec<f64> = points
        .iter()
        .step_by(points.len().div_ceil(100_000))
        .map(|p| p[2])
        .collect();
    z.sort_unstable_by(f64::total_cmp);
    let low = z[z.len() / 50];
    Some(
        points
            .iter()
            .copied()
            .filter(|p| p[2] <= low + GROUND_BAND)
            .collect(),
    )
}

/// A ground cell: its centre and the log of its returns per square metre.
type Cell = ([f64; 2], f64);

/// Each ground cell with [`MIN_COUNT`] returns.
fn density(ground: &[[f64; 3]]) -> Vec<Cell> {
    let mut counts = std::collections::HashMap::<(i64, i64), u32>::new();
    for p in ground {
        *counts
            .entry(((p[0] / CELL).floor() as i64, (p[1] / CELL).floor() as i64))
            .or_default() += 1;
    }
    let mut cells: Vec<Cell> = counts
        .into_iter()
        .filter(|&(_, n)| n >= MIN_COUNT)
        .map(|((i, j), n)| {
            (
                [(i as f64 + 0.5) * CELL, (j as f64 + 0.5) * CELL],
                (f64::from(n) / (CELL * CELL)).ln(),
            )
        })
        .collect();
    cells.sort_by(|a, b| a.0[0].total_cmp(&b.0[0]).then(a.0[1].total_cmp(&b.0[1])));
    cells
}

/// The position on a grid of `step` over `[lo, hi]`, and of `heights`
/// the height, whose falloff fits the cells' log-density best.
fn search(
    cells: &[Cell],
    lo: [f64; 2],
    hi: [f64; 2],
    step: f64,
    heights: &[f64],
) -> Option<([f64; 2], f64)> {
    let n = |k: usize| ((hi[k] - lo[k]) / step).round() as usize + 1;
    let mut residuals = Vec::with_capacity(cells.len());
    let mut best: Option<(f64, [f64; 2], f64)> = None;
    for i in 0..n(0) {
        for j in 0..n(1) {
            let at = [lo[0] + i as f64 * step, lo[1] + j as f64 * step];
            for &h in heights {
                let cost = misfit(cells, at, h, &mut residuals);
                if best.is_none_or(|b| cost < b.0) {
                    best = Some((cost, at, h));
                }
            }
        }
    }
    best.map(|(_, at, h)| (at, h))
}

/// How far the cells' log-density strays from the falloff of a scanner
/// at `at`, `h` over the ground, its scale fitted: the mean deviation of
/// the residuals from their median.
fn misfit(cells: &[Cell], at: [f64; 2], h: f64, e: &mut Vec<f64>) -> f64 {
    e.clear();
    e.extend(cells.iter().map(|&(c, log)| {
        let r2 = (c[0] - at[0]).powi(2) + (c[1] - at[1]).powi(2);
        let r = r2.sqrt().max(CELL / 2.0);
        log + r.ln() + (r2 + h * h).ln()
    }));
    let Some(centre) = median(e) else {
        return f64::INFINITY;
    };
    e.iter().map(|v| (v - centre).abs()).sum::<f64>() / e.len() as f64
}

/// The ground's height near `at`: the median of its returns within 10 m.
fn ground_z_near(ground: &[[f64; 3]], at: [f64; 2]) -> Option<f64> {
    let mut z: Vec<f64> = ground
        .iter()
        .filter(|p| (p[0] - at[0]).hypot(p[1] - at[1]) < 10.0)
        .map(|p| p[2])
        .collect();
    median(&mut z)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What a scanner at `at`, 1.6 m over flat ground at z = 0, returns
    /// from the ground over a 140-degree field of view facing +y (0.2
    /// degree steps, 2 to 20 degrees down), and a facade 12 m ahead.
    fn scanned_from(at: [f64; 2]) -> Vec<[f64; 3]> {
        let mut points = Vec::new();
        for a in 0..700 {
            let azimuth = (20.0 + 0.2 * f64::from(a)).to_radians();
            for e in 0..90 {
                let down = (2.0 + 0.2 * f64::from(e)).to_radians();
                let r = 1.6 / down.tan();
                if r * azimuth.sin() > 12.0 {
                    continue; // behind the facade
                }
                points.push([at[0] + r * azimuth.cos(), at[1] + r * azimuth.sin(), 0.0]);
            }
            for z in 0..60 {
                points.push([
                    at[0] + 12.0 / azimuth.tan(),
                    at[1] + 12.0,
                    0.1 * f64::from(z),
                ]);
            }
        }
        points
    }

    #[test]
    fn the_grounds_falloff_tells_where_the_scanner_stood() {
        let at = estimated(&scanned_from([3.0, -12.0])).expect("a position");
        assert!((at[0] - 3.0).hypot(at[1] + 12.0) < 0.5, "{at:?}");
        assert!((at[2] - 1.6).abs() <= 0.4, "{at:?}");
    }

    #[test]
    fn a_few_points_tell_nothing() {
        assert_eq!(estimated(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]), None);
        assert_eq!(estimated(&[]), None);
    }
}
