//! A refined line's inliers as walls: split along it at gaps too long,
//! each piece's heights into runs split at slabs.

use super::Wall;
use crate::fit::FitInput;
use crate::fit::buckets::sort_by_position;
use crate::fit::line::Line;
use crate::fit::order_stats::span;

/// Gaps in height longer than this separate runs (a slab between stories).
const SLAB_GAP: f64 = 0.4;
const Z_STEP: f64 = 0.1;

/// Shorter pieces are not kept before joining: a stripe seen through a
/// narrow window is a piece; a few returns on a line are not.
pub(super) const MIN_PIECE: f64 = 0.2;

/// The wall on `line` over all of `inliers`, whatever the gaps between
/// them; None without any.
pub(in crate::fit) fn whole(
    input: &FitInput,
    line: Line,
    inliers: Vec<u32>,
    rms: f64,
) -> Option<Wall> {
    pieces(input, line, inliers, rms, f64::INFINITY, 0.0)
        .into_iter()
        .next()
}

/// Splits inliers along the wall at gaps longer than `max_gap`, and each
/// piece's heights into runs; pieces shorter than `min_length` are dropped.
pub(super) fn pieces(
    input: &FitInput,
    line: Line,
    inliers: Vec<u32>,
    rms: f64,
    max_gap: f64,
    min_length: f64,
) -> Vec<Wall> {
    let pts = &input.points;
    let u_of = |i: u32| line.u([pts[i as usize][0], pts[i as usize][1]]);
    // Positions from the first inlier's as f32 (microns along a wall of
    // a hundred metres): a facade's million inliers, sorted, are the
    // refit's peak of memory.
    let from = inliers.first().map_or(0.0, |&i| u_of(i));
    let mut by_u: Vec<(f32, u32)> = inliers
        .iter()
        .map(|&i| ((u_of(i) - from) as f32, i))
        .collect();
    drop(inliers);
    sort_by_position(
        &mut by_u,
        |t| f64::from(t.0),
        |a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)),
    );
    let gap = max_gap as f32;
    let mut out = Vec::new();
    let mut start = 0;
    for k in 0..by_u.len() {
        if k + 1 == by_u.len() || by_u[k + 1].0 - by_u[k].0 > gap {
            let members: Vec<u32> = by_u[start..=k].iter().map(|x| x.1).collect();
            let u = [u_of(by_u[start].1), u_of(by_u[k].1)];
            start = k + 1;
            if u[1] - u[0] < min_length {
                continue;
            }
            let runs = height_runs(members.iter().map(|&i| pts[i as usize][2]));
            out.push(Wall {
                line,
                u,
                runs,
                inliers: members,
                rms,
                stories: Vec::new(),
                openings: Vec::new(),
                unseen: Vec::new(),
            });
        }
    }
    out
}

/// Height runs of a wall's points: 10 cm bins, split at empty spans over
/// `SLAB_GAP`; runs thinner than two bins are stray points, not wall.
pub(super) fn height_runs(zs: impl Iterator<Item = f64> + Clone) -> Vec<[f64; 2]> {
    // Heights in bins half a slab gap tall: no gap within a bin splits a
    // run, so the bins' lowest, highest and counts give the runs that a
    // sort of every height would. Two passes, no copy of the heights.
    let (lo, hi) = span(zs.clone());
    if lo > hi {
        return Vec::new();
    }
    let bin_height = SLAB_GAP / 2.0;
    let n = ((hi - lo) / bin_height) as usize + 1;
    let mut bins = vec![(f64::INFINITY, f64::NEG_INFINITY, 0usize); n];
    for z in zs {
        let b = &mut bins[(((z - lo) / bin_height) as usize).min(n - 1)];
        *b = (b.0.min(z), b.1.max(z), b.2 + 1);
    }
    let mut runs = Vec::new();
    let mut close = |run: (f64, f64, usize)| {
        if run.1 - run.0 >= 2.0 * Z_STEP && run.2 >= 10 {
            runs.push([run.0, run.1]);
        }
    };
    let mut run: Option<(f64, f64, usize)> = None;
    for b in bins.into_iter().filter(|b| b.2 > 0) {
        run = Some(match run {
            Some(r) if b.0 - r.1 <= SLAB_GAP => (r.0, b.1, r.2 + b.2),
            Some(r) => {
                close(r);
                b
            }
            None => b,
        });
    }
    run.into_iter().for_each(&mut close);
    runs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn height_runs_split_where_a_sort_of_the_heights_shows_a_slab_gap() {
        // The definition: sorted heights, split at gaps over SLAB_GAP; a
        // run needs two height steps and ten points.
        let by_sorting = |zs: &[f64]| {
            let mut zs = zs.to_vec();
            zs.sort_by(f64::total_cmp);
            let mut runs = Vec::new();
            let mut start = 0;
            for k in 0..zs.len() {
                if k + 1 == zs.len() || zs[k + 1] - zs[k] > SLAB_GAP {
                    if zs[k] - zs[start] >= 2.0 * Z_STEP && k + 1 - start >= 10 {
                        runs.push([zs[start], zs[k]]);
                    }
                    start = k + 1;
                }
            }
            runs
        };
        for seed in 0..50u64 {
            // Clusters of heights with gaps around SLAB_GAP, and strays.
            let zs: Vec<f64> = (0..400u64)
                .map(|i| {
                    let h = (i * 2654435761 + seed * 40503) % 1000;
                    let cluster = (h % 5) as f64 * (SLAB_GAP + 0.02 * (seed % 5) as f64 - 0.04);
                    cluster + (h / 5) as f64 * 0.001 * (1 + seed % 3) as f64
                })
                .collect();
            assert_eq!(
                height_runs(zs.iter().copied()),
                by_sorting(&zs),
                "seed {seed}"
            );
        }
        assert!(height_runs(std::iter::empty()).is_empty());
    }
}
