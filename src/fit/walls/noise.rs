//! The scan's range noise, measured on its strongest planes: every
//! wall's inlier band is set from it (between it and twice it), and a
//! statistic needs no more than half a million returns.

use rayon::prelude::*;

use super::Proposal;
use super::refine::refine_every;
use crate::fit::cells::Grid;
use crate::fit::laps::Laps;
use crate::fit::line::Line;
use crate::fit::order_stats::{median, weighted_median};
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
    median(&mut d).map_or(f64::INFINITY, |m| 1.4826 * m)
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
    let mut sigmas: Vec<(f64, f64)> = proposals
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
            (n >= 50).then(|| (robust_sigma(input, &refined, &inliers), n as f64))
        })
        .collect();
    weighted_median(&mut sigmas).map_or(params.noise, |sigma| sigma.max(params.noise))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::walls::scenes::gridded;

    #[test]
    fn a_large_scans_noise_measured_on_a_sample_is_the_noise_measured_on_all_of_it() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        // Four walls of a 12 x 8 m room, sigma 1, 2, 2 and 3 cm, with more
        // points than NOISE_SAMPLE: the noise is measured on a sample.
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(3);
        let mut input = FitInput {
            setups: vec![[6.0, -20.0, 1.5]],
            ..FitInput::default()
        };
        let walls = [
            ([0.0_f64, 0.0], [12.0_f64, 0.0], 0.01),
            ([12.0, 0.0], [12.0, 8.0], 0.02),
            ([12.0, 8.0], [0.0, 8.0], 0.02),
            ([0.0, 8.0], [0.0, 0.0], 0.03),
        ];
        for (a, b, sigma) in walls {
            let across = Normal::new(0.0, sigma).unwrap_or_else(|_| unreachable!());
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let len = dx.hypot(dy);
            let n = [-dy / len, dx / len];
            for k in 0..650_000 {
                let (t, z) = ((k % 1000) as f64 / 1000.0, (k / 1000) as f64 * 0.0045);
                let e = across.sample(&mut rng);
                input
                    .points
                    .push([a[0] + t * dx + e * n[0], a[1] + t * dy + e * n[1], z]);
                input.setup_of.push(0);
            }
        }
        let (input, params, grid) = gridded(input, 0.001);
        let proposals: Vec<Proposal> = grid.hough(&params);
        assert!(proposals.len() >= 4, "{} proposals", proposals.len());
        let halt = std::sync::atomic::AtomicBool::new(false);
        let laps = Laps::new(&halt);
        let whole = noise_of(&input, &grid, &params, &proposals, &laps, 1);
        let sampled = measured_noise(&input, &grid, &params, &proposals, &laps);
        assert!(input.points.len() > 2 * NOISE_SAMPLE, "sampled");
        // The weighted median of 1, 2, 2, 3 cm: a wall of 2 cm.
        assert!((whole - 0.02).abs() < 0.002, "whole {whole}");
        assert!(
            (sampled - whole).abs() < 0.01 * whole,
            "sampled {sampled} whole {whole}"
        );
    }
}
