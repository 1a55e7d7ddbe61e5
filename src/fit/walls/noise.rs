//! The scan's range noise, measured on its strongest planes: every
//! wall's inlier band is set from it (between it and twice it), and a
//! statistic needs no more than half a million returns.

use rayon::prelude::*;

use super::{Proposal, refine_every};
use crate::fit::cells::Grid;
use crate::fit::laps::Laps;
use crate::fit::line::Line;
use crate::fit::{FitInput, Params};

/// A robust sigma of the distances of points to a line (scaled MAD).
pub(super) fn robust_sigma(input: &FitInput, line: &Line, inliers: &[u32]) -> f64 {
    let mut d: Vec<f64> = inliers
        .iter()
        .map(|&i| {
            line.dist([input.points[i as usize][0], input.points[i as usize][1]])
                .abs()
        })
        .collect();
    if d.is_empty() {
        return f64::INFINITY;
    }
    let mid = d.len() / 2;
    1.4826 * *d.select_nth_unstable_by(mid, f64::total_cmp).1
}

/// The noise is a statistic: half a million returns measure it as well
/// as a large scan's every return, so a larger scan's is measured on every
/// k-th of its points (in cell order, so the same for the same points).
pub(super) const NOISE_SAMPLE: usize = 500_000;

/// The scan's noise as its strongest planes show it: the median robust
/// sigma of the Hough proposals, weighted by their points. Never below the
/// configured floor.
pub(super) fn measured_noise(
    input: &FitInput,
    grid: &Grid,
    params: &Params,
    proposals: &[Proposal],
    laps: &Laps,
) -> f64 {
    let every = input.points.len().div_ceil(NOISE_SAMPLE).max(1);
    let noise = noise_of(input, grid, params, proposals, laps, every as u32);
    tracing::debug!("measured noise {noise:.5} m (on one point in {every})");
    noise
}

/// [`measured_noise`] on the points whose index is a multiple of `every`.
pub(super) fn noise_of(
    input: &FitInput,
    grid: &Grid,
    params: &Params,
    proposals: &[Proposal],
    laps: &Laps,
    every: u32,
) -> f64 {
    const PROBE_BAND: f64 = 0.08;
    let mut sigmas: Vec<(f64, usize)> = proposals
        .par_iter()
        .filter(|_| !laps.halted())
        .filter_map(|(line, u)| {
            let (refined, inliers, _) = refine_every(
                input,
                grid,
                params,
                *line,
                *u,
                &[4.0 * params.cell, 2.0 * PROBE_BAND, PROBE_BAND],
                every,
            )?;
            let n = inliers.len() * every as usize;
            (n >= 50).then(|| (robust_sigma(input, &refined, &inliers), n))
        })
        .collect();
    if sigmas.is_empty() {
        return params.noise;
    }
    sigmas.sort_by(|a, b| a.0.total_cmp(&b.0));
    let total: usize = sigmas.iter().map(|s| s.1).sum();
    let mut acc = 0;
    for (sigma, n) in &sigmas {
        acc += n;
        if 2 * acc >= total {
            return sigma.max(params.noise);
        }
    }
    params.noise
}
