//! The plan-view grid every default-method stage shares: points bucketed
//! into small xy cells (the points sorted by cell once, each cell a range
//! of them), which cells hold vertical evidence (points stacked over a
//! height), a kiddo tree over cell centroids for neighbourhood queries,
//! and the Hough transform that proposes wall lines from the vertical
//! cells.

use std::borrow::Cow;

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;

use super::buckets::{by_bucket, by_bucket_par};
use super::line::Line;
use super::{FitInput, Params};

/// Height bins for the vertical test.
const Z_BIN: f64 = 0.25;
/// A cell is vertical when points fill this many consecutive height bins.
const VERTICAL_RUN: u32 = 3;
/// Hough resolution.
const THETA_STEPS: usize = 360;

pub struct Cell {
    pub start: u32,
    pub len: u32,
    pub centroid: [f64; 2],
    pub vertical: bool,
}

/// Cells of points in cell order: each cell is a range of them.
pub struct Grid {
    pub cells: Vec<Cell>,
    tree: Option<ImmutableKdTree<f64, 2>>,
}

fn longest_run(bits: u128) -> u32 {
    let (mut best, mut b) = (0, bits);
    while b != 0 {
        b &= b << 1;
        best += 1;
    }
    best
}

/// The cell of a plan position, as grid coordinates (saturating: the
/// fitted points lie within 1e8 m, 2e9 cells of 5 cm).
fn cell_of(p: &[f64; 3], cell: f64) -> (i32, i32) {
    (floor_i32(p[0] / cell), floor_i32(p[1] / cell))
}

/// `v.floor() as i32` without a call into libm (the baseline x86-64 has
/// no rounding instruction), for the sort's millions of points.
pub fn floor_i32(v: f64) -> i32 {
    let t = v as i32;
    if f64::from(t) > v { t - 1 } else { t }
}

/// Columns of cells are bucketed into at most this many stripes.
const STRIPES: usize = 1 << 16;

/// `input`'s points in plan-cell order: cells by x, then y, and within a
/// cell in input order. Every stage then reads a cell's points, and a
/// wall's, from one stretch of memory instead of all over the scan.
/// Borrowed when they are in that order already.
pub fn in_cell_order(input: &FitInput, cell: f64) -> Cow<'_, FitInput> {
    if is_in_cell_order(&input.points, cell) {
        return Cow::Borrowed(input);
    }
    Cow::Owned(gather_in_cell_order(
        input.points.len(),
        |i| input.points[i],
        |i| input.setup_of[i],
        input.setups.clone(),
        cell,
    ))
}

/// [`in_cell_order`] of an input the caller is done with: its points are
/// let go as soon as the ordered ones are made, not held beside them.
pub fn into_cell_order(input: FitInput, cell: f64) -> FitInput {
    if is_in_cell_order(&input.points, cell) {
        return input;
    }
    let order = cell_order(input.points.len(), |i| input.points[i], cell);
    let FitInput {
        points,
        setup_of,
        setups,
    } = input;
    let ordered = order.par_iter().map(|&i| points[i as usize]).collect();
    drop(points);
    FitInput {
        points: ordered,
        setup_of: order.par_iter().map(|&i| setup_of[i as usize]).collect(),
        setups,
    }
}

/// Where points in cell order lie whose x is within `[x0, x1]`: one
/// stretch of them, and a few beside it in the same columns.
fn columns_within(points: &[[f64; 3]], x0: f64, x1: f64, cell: f64) -> std::ops::Range<usize> {
    let (c0, c1) = (floor_i32(x0 / cell), floor_i32(x1 / cell));
    let start = points.partition_point(|p| floor_i32(p[0] / cell) < c0);
    let end = points.partition_point(|p| floor_i32(p[0] / cell) <= c1);
    start..end.max(start)
}

/// Where points in cell order lie in the plan box `[lo, hi]`: a stretch
/// of each column under it, and a few points beside it in the same cells.
pub fn within_box(
    points: &[[f64; 3]],
    lo: [f64; 2],
    hi: [f64; 2],
    cell: f64,
) -> Vec<std::ops::Range<usize>> {
    let columns = columns_within(points, lo[0], hi[0], cell);
    let (r0, r1) = (floor_i32(lo[1] / cell), floor_i32(hi[1] / cell));
    let mut out = Vec::new();
    let mut at = columns.start;
    while at < columns.end {
        let c = floor_i32(points[at][0] / cell);
        let rest = &points[at..columns.end];
        let column = &rest[..rest.partition_point(|p| floor_i32(p[0] / cell) == c)];
        let a = column.partition_point(|p| floor_i32(p[1] / cell) < r0);
        let b = column.partition_point(|p| floor_i32(p[1] / cell) <= r1);
        if b > a {
            out.push(at + a..at + b);
        }
        at += column.len();
    }
    out
}

fn is_in_cell_order(points: &[[f64; 3]], cell: f64) -> bool {
    // Chunks that overlap by one point, each point's cell taken once.
    const CHUNK: usize = 1 << 14;
    (0..points.len().div_ceil(CHUNK)).into_par_iter().all(|c| {
        let chunk = &points[c * CHUNK..((c + 1) * CHUNK + 1).min(points.len())];
        let mut cells = chunk.iter().map(|p| cell_of(p, cell));
        let Some(mut last) = cells.next() else {
            return true;
        };
        cells.all(|k| std::mem::replace(&mut last, k) <= k)
    })
}

/// The `n` points that `point` and `setup_of` give by index, in plan-cell
/// order ([`in_cell_order`]), as one input.
pub fn gather_in_cell_order(
    n: usize,
    point: impl Fn(usize) -> [f64; 3] + Sync,
    setup_of: impl Fn(usize) -> u32 + Sync,
    setups: Vec<[f64; 3]>,
    cell: f64,
) -> FitInput {
    let order = cell_order(n, &point, cell);
    FitInput {
        points: order.par_iter().map(|&i| point(i as usize)).collect(),
        setup_of: order.par_iter().map(|&i| setup_of(i as usize)).collect(),
        setups,
    }
}

/// The indices of the `n` points that `point` gives, in plan-cell order.
/// Only the indices are kept once sorted: the copy made in that order is
/// a refit's peak of memory, and a cell key beside each index would add
/// 8 bytes a point to it.
fn cell_order(n: usize, point: impl Fn(usize) -> [f64; 3] + Sync, cell: f64) -> Vec<u32> {
    let keys: Vec<(i32, i32, u32)> = (0..n)
        .into_par_iter()
        .map(|i| {
            let (x, y) = cell_of(&point(i), cell);
            (x, y, i as u32)
        })
        .collect();
    let (lo, hi) = keys.iter().fold((i32::MAX, i32::MIN), |(lo, hi), k| {
        (lo.min(k.0), hi.max(k.0))
    });
    // Stripes of whole columns, a few thousand points each, sorted apart
    // on every core.
    let mut shift = 0;
    while (i64::from(hi) - i64::from(lo)) >> shift >= STRIPES as i64 {
        shift += 1;
    }
    let stripe = |k: &(i32, i32, u32)| ((i64::from(k.0) - i64::from(lo)) >> shift) as usize;
    let (starts, mut sorted) = by_bucket_par(&keys, STRIPES, stripe, |k| *k);
    drop(keys);
    let mut stripes = Vec::new();
    let mut rest = sorted.as_mut_slice();
    for s in 0..STRIPES {
        let (head, tail) = rest.split_at_mut(starts[s + 1] - starts[s]);
        if !head.is_empty() {
            stripes.push(head);
        }
        rest = tail;
    }
    // Stable: a stripe is in input order, and a column's points come in
    // runs (scan lines), which a merge sort takes whole.
    stripes.par_iter_mut().for_each(|s| sort_stripe(s));
    sorted.par_iter().map(|k| k.2).collect()
}

/// A stripe's keys by cell, stable: a counting sort by row where the
/// stripe is one column of few rows (the usual case), else a merge sort.
fn sort_stripe(s: &mut [(i32, i32, u32)]) {
    let column = s[0].0;
    let (lo, hi) = s.iter().fold((i32::MAX, i32::MIN), |(lo, hi), k| {
        (lo.min(k.1), hi.max(k.1))
    });
    let rows = (i64::from(hi) - i64::from(lo) + 1) as usize;
    if rows > 4 * s.len() + 64 || s.iter().any(|k| k.0 != column) {
        s.sort_by_key(|k| (k.0, k.1));
        return;
    }
    let (_, sorted) = by_bucket(s.iter(), rows, |k| (k.1 - lo) as usize, |k| *k);
    s.copy_from_slice(&sorted);
}

/// The cells of `points[range]`, which begins at a cell's first point.
fn cells_of(points: &[[f64; 3]], range: std::ops::Range<usize>, z0: f64, cell: f64) -> Vec<Cell> {
    let mut cells = Vec::new();
    let mut start = range.start;
    while start < range.end {
        let k = cell_of(&points[start], cell);
        let mut end = start;
        let (mut sx, mut sy, mut bits) = (0.0, 0.0, 0u128);
        while end < range.end && cell_of(&points[end], cell) == k {
            let p = points[end];
            sx += p[0];
            sy += p[1];
            let b = (((p[2] - z0) / Z_BIN) as i64).clamp(0, 127);
            bits |= 1u128 << b;
            end += 1;
        }
        let n = (end - start) as f64;
        cells.push(Cell {
            start: start as u32,
            len: (end - start) as u32,
            centroid: [sx / n, sy / n],
            vertical: longest_run(bits) >= VERTICAL_RUN,
        });
        start = end;
    }
    cells
}

/// Hough votes in theta rows of `rhos` slots. Each cell's slot in each
/// row is worked out once (on every core), for its vote and for taking
/// the vote back; the strongest slot of each row is kept as votes go,
/// and only a row whose strongest slot lost a vote is scanned again.
struct Accumulator {
    votes: Vec<u32>,
    rhos: usize,
    /// `THETA_STEPS` slots per cell (the fitted points lie within a few
    /// kilometres of their median, so every slot index fits 32 bits).
    slots: Vec<u32>,
    /// Per row: its most votes and, as `Reverse`, the lowest slot that
    /// has them (the slot a scan of the whole accumulator would take).
    rows: Vec<(u32, std::cmp::Reverse<usize>)>,
    stale: Vec<bool>,
}

impl Accumulator {
    fn new(cells: &[[f64; 2]], trig: &[(f64, f64)], reach: f64, rho_step: f64) -> Accumulator {
        let rhos = (2.0 * reach / rho_step) as usize + 2;
        let bin = |c: &[f64; 2], (co, si): (f64, f64)| {
            (((c[0] * co + c[1] * si) + reach) / rho_step) as usize
        };
        let slots: Vec<u32> = cells
            .par_iter()
            .flat_map_iter(|c| {
                trig.iter()
                    .enumerate()
                    .map(move |(k, t)| (k * rhos + bin(c, *t).min(rhos - 1)) as u32)
            })
            .collect();
        let mut votes = vec![0u32; THETA_STEPS * rhos];
        for &s in &slots {
            votes[s as usize] += 1;
        }
        let mut acc = Accumulator {
            votes,
            rhos,
            slots,
            rows: vec![(0, std::cmp::Reverse(0)); THETA_STEPS],
            stale: vec![true; THETA_STEPS],
        };
        acc.rescan();
        acc
    }

    fn rescan(&mut self) {
        for k in (0..THETA_STEPS).filter(|&k| std::mem::take(&mut self.stale[k])) {
            let row = &self.votes[k * self.rhos..(k + 1) * self.rhos];
            let (r, &v) = row
                .iter()
                .enumerate()
                .max_by_key(|(r, v)| (**v, std::cmp::Reverse(*r)))
                .unwrap_or((0, &0));
            self.rows[k] = (v, std::cmp::Reverse(k * self.rhos + r));
        }
    }

    /// The most votes of any slot, and the lowest slot that has them.
    fn strongest(&mut self) -> (u32, usize) {
        self.rescan();
        let (votes, std::cmp::Reverse(slot)) = self
            .rows
            .iter()
            .max()
            .copied()
            .unwrap_or((0, std::cmp::Reverse(0)));
        (votes, slot)
    }

    /// Takes back the votes of cell `i`.
    fn withdraw(&mut self, i: usize) {
        let of_cell = &self.slots[i * THETA_STEPS..(i + 1) * THETA_STEPS];
        for (k, &s) in of_cell.iter().enumerate() {
            let slot = &mut self.votes[s as usize];
            self.stale[k] |= *slot == self.rows[k].0;
            *slot = slot.saturating_sub(1);
        }
    }

    fn clear(&mut self, slot: usize) {
        self.votes[slot] = 0;
        self.stale[slot / self.rhos] = true;
    }
}

impl Grid {
    /// The grid of points in cell order ([`in_cell_order`]), its cells
    /// gathered on every core in stretches that begin at a cell's start.
    pub fn build(points: &[[f64; 3]], cell: f64) -> Grid {
        let z0 = points
            .par_iter()
            .map(|p| p[2])
            .reduce(|| f64::INFINITY, f64::min);
        let parts = 4 * rayon::current_num_threads();
        let mut bounds: Vec<usize> = (0..=parts).map(|i| i * points.len() / parts).collect();
        for b in bounds.iter_mut().skip(1) {
            while *b < points.len()
                && *b > 0
                && cell_of(&points[*b], cell) == cell_of(&points[*b - 1], cell)
            {
                *b += 1;
            }
        }
        bounds.dedup();
        let cells: Vec<Cell> = bounds
            .par_windows(2)
            .flat_map_iter(|w| cells_of(points, w[0]..w[1], z0, cell))
            .collect();
        let centroids: Vec<[f64; 2]> = cells.iter().map(|c| c.centroid).collect();
        let tree = ImmutableKdTree::new_from_slice(&centroids).ok();
        Grid { cells, tree }
    }

    pub fn points_of(&self, cell: &Cell) -> std::ops::Range<u32> {
        cell.start..cell.start + cell.len
    }

    /// Points within `band` of `line` whose position along it lies in `u`,
    /// found by radius queries on cell centroids at stations along the line.
    pub fn near_line(
        &self,
        points: &[[f64; 3]],
        line: &Line,
        u: [f64; 2],
        band: f64,
        cell: f64,
    ) -> Vec<u32> {
        self.near_line_every(points, line, u, band, cell, 1)
    }

    /// [`Grid::near_line`] of the points whose index is a multiple of
    /// `every`: a sample of them, the same for the same points.
    pub fn near_line_every(
        &self,
        points: &[[f64; 3]],
        line: &Line,
        u: [f64; 2],
        band: f64,
        cell: f64,
        every: u32,
    ) -> Vec<u32> {
        let Some(tree) = &self.tree else {
            return Vec::new();
        };
        const STATION: f64 = 1.0;
        let reach = band + cell;
        let radius2 = (STATION / 2.0).powi(2) + reach * reach;
        // Every point of a cell lies within its diagonal of the centroid:
        // cells farther than that from the band hold none of its points.
        let spread = cell * std::f64::consts::SQRT_2;
        let mut out = Vec::new();
        let mut s = u[0] - reach;
        while s < u[1] + reach {
            let q = line.at(s + STATION / 2.0);
            let found = tree
                .query(&q)
                .within::<SquaredEuclidean<f64>>(radius2)
                .unsorted()
                .execute();
            for item in found {
                let c = &self.cells[item.item as usize];
                let cu = line.u(c.centroid);
                // Each cell belongs to the one station whose slice holds its centroid.
                if cu < s || cu >= s + STATION {
                    continue;
                }
                let off = line.dist(c.centroid).abs();
                if off > band + spread || cu < u[0] - spread || cu > u[1] + spread {
                    continue;
                }
                // A cell wholly inside band and span (a micron to spare
                // for rounding) needs no test of its points.
                let inside = spread + 1e-6;
                let of_cell = self.points_of(c);
                let sampled =
                    (of_cell.start.next_multiple_of(every)..of_cell.end).step_by(every as usize);
                if off + inside <= band && cu - inside >= u[0] && cu + inside <= u[1] {
                    out.extend(sampled);
                    continue;
                }
                for i in sampled {
                    let p = points[i as usize];
                    let xy = [p[0], p[1]];
                    let pu = line.u(xy);
                    if line.dist(xy).abs() <= band && pu >= u[0] && pu <= u[1] {
                        out.push(i);
                    }
                }
            }
            s += STATION;
        }
        out
    }

    /// Wall lines proposed by a Hough transform over the vertical cells,
    /// strongest first; each cell votes for one line only.
    pub fn hough(&self, params: &Params) -> Vec<(Line, [f64; 2])> {
        let verticals: Vec<[f64; 2]> = self
            .cells
            .iter()
            .filter(|c| c.vertical)
            .map(|c| c.centroid)
            .collect();
        if verticals.is_empty() {
            return Vec::new();
        }
        // Work relative to the centroid so offsets stay small.
        let n = verticals.len() as f64;
        let o = [
            verticals.iter().map(|c| c[0]).sum::<f64>() / n,
            verticals.iter().map(|c| c[1]).sum::<f64>() / n,
        ];
        let rel: Vec<[f64; 2]> = verticals
            .iter()
            .map(|c| [c[0] - o[0], c[1] - o[1]])
            .collect();
        let reach = rel.iter().map(|c| c[0].hypot(c[1])).fold(0.0, f64::max) + 1.0;
        let rho_step = params.cell;
        let trig: Vec<(f64, f64)> = (0..THETA_STEPS)
            .map(|k| {
                let t = std::f64::consts::PI * k as f64 / THETA_STEPS as f64;
                (t.cos(), t.sin())
            })
            .collect();
        let mut acc = Accumulator::new(&rel, &trig, reach, rho_step);
        let mut active = vec![true; rel.len()];
        let min_votes = ((params.min_proposal_length / params.cell) / 2.0).ceil() as u32;
        let band = 1.5 * params.cell;
        let mut out = Vec::new();
        for _ in 0..rel.len() {
            let (votes, best) = acc.strongest();
            if votes < min_votes {
                break;
            }
            let (k, r) = (best / acc.rhos, best % acc.rhos);
            let theta = std::f64::consts::PI * k as f64 / THETA_STEPS as f64;
            let mut line = Line::from_angle(theta, (r as f64 + 0.5) * rho_step - reach);
            let near = |line: &Line| -> Vec<usize> {
                (0..rel.len())
                    .filter(|&i| active[i] && line.dist(rel[i]).abs() <= band)
                    .collect()
            };
            let mut members = near(&line);
            if let Some((refined, _)) = Line::fit(members.iter().map(|&i| rel[i]), &line) {
                line = refined;
                members = near(&line);
            }
            if members.is_empty() {
                acc.clear(best);
                continue;
            }
            for &i in &members {
                acc.withdraw(i);
                active[i] = false;
            }
            let mut us: Vec<f64> = members.iter().map(|&i| line.u(rel[i])).collect();
            us.sort_unstable_by(f64::total_cmp);
            let global = Line {
                n: line.n,
                d: line.d + line.n[0] * o[0] + line.n[1] * o[1],
            };
            let shift = global.u(o) - line.u([0.0, 0.0]);
            let min_length = params.min_proposal_length * 0.5;
            for [a, b] in stretches(&us, params.max_gap, min_length) {
                out.push((global, [a + shift, b + shift]));
            }
        }
        out
    }
}

/// The stretches of the sorted positions `us`, split where the gap is
/// longer than `max_gap`, that are `min_length` long or more.
fn stretches(us: &[f64], max_gap: f64, min_length: f64) -> Vec<[f64; 2]> {
    let mut out = Vec::new();
    let Some(&first) = us.first() else {
        return out;
    };
    let mut start = first;
    for w in 0..us.len() {
        let last = w + 1 == us.len();
        if last || us[w + 1] - us[w] > max_gap {
            if us[w] - start >= min_length {
                out.push([start, us[w]]);
            }
            if !last {
                start = us[w + 1];
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input(points: &[[f64; 3]]) -> FitInput {
        FitInput {
            points: points.to_vec(),
            setup_of: (0..points.len() as u32).collect(),
            setups: vec![[0.0; 3]],
        }
    }

    #[test]
    fn cell_order_is_by_x_then_y_and_keeps_input_order_within_a_cell() {
        let points = [
            [0.12, 0.01, 1.0],
            [-0.01, 0.30, 2.0],
            [0.11, 0.02, 3.0],
            [-0.02, -0.30, 4.0],
            [0.13, -0.01, 5.0],
        ];
        let ordered = in_cell_order(&input(&points), 0.05).into_owned();
        // Columns -1 (y -0.30, then 0.30), then column 2 (y -0.01, then
        // the two points of cell (2, 0) in their input order).
        assert_eq!(ordered.setup_of, vec![3, 1, 4, 0, 2]);
        let same: Vec<[f64; 3]> = ordered
            .setup_of
            .iter()
            .map(|&i| points[i as usize])
            .collect();
        assert_eq!(ordered.points, same, "each point keeps its setup");
        assert_eq!(
            columns_within(&ordered.points, -0.06, 0.0, 0.05),
            0..2,
            "column -1"
        );
        assert_eq!(
            columns_within(&ordered.points, 0.1, 0.149, 0.05),
            2..5,
            "column 2"
        );
        assert_eq!(
            columns_within(&ordered.points, 0.3, 0.4, 0.05),
            5..5,
            "none"
        );
        // Column -1 holds y -0.30 and 0.30, column 2 y -0.01 and 0.01.
        assert_eq!(
            within_box(&ordered.points, [-0.1, 0.0], [0.2, 0.4], 0.05),
            vec![1..2, 3..5]
        );
        let owned = into_cell_order(input(&points), 0.05);
        assert_eq!(
            (owned.points, owned.setup_of),
            (ordered.points.clone(), ordered.setup_of.clone())
        );
        let grid = Grid::build(&ordered.points, 0.05);
        let lens: Vec<u32> = grid.cells.iter().map(|c| c.len).collect();
        assert_eq!(lens, vec![1, 1, 1, 2]);
    }

    #[test]
    fn cell_order_holds_across_kilometres() {
        // More columns than stripes: several columns share a stripe.
        let points = [
            [3000.0, 2.0, 0.0],
            [-3000.0, 1.0, 0.0],
            [3000.01, 1.0, 0.0],
            [0.0, 0.0, 0.0],
            [-3000.0, 0.5, 0.0],
        ];
        let ordered = in_cell_order(&input(&points), 0.05).into_owned();
        assert_eq!(ordered.setup_of, vec![4, 1, 3, 2, 0]);
        assert!(
            matches!(in_cell_order(&ordered, 0.05), Cow::Borrowed(_)),
            "points in order are not copied again"
        );
    }

    #[test]
    fn near_line_is_every_point_within_the_band_and_span_whether_cells_are_whole_or_cut_or_sampled()
    {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(5);
        let points: Vec<[f64; 3]> = (0..20_000)
            .map(|_| {
                [
                    rng.random_range(-3.0..9.0),
                    rng.random_range(-4.0..4.0),
                    1.0,
                ]
            })
            .collect();
        let ordered = in_cell_order(&input(&points), 0.1).into_owned();
        let grid = Grid::build(&ordered.points, 0.1);
        let n = [0.28_f64.cos(), 0.28_f64.sin()];
        let line = Line { n, d: 0.7 };
        // Bands narrower and wider than a cell's diagonal (0.14 m); all
        // points, and every third.
        for (band, every) in [(0.05, 1), (0.2, 1), (0.45, 1), (0.05, 3), (0.45, 3)] {
            let u = [-1.3, 4.2];
            let mut found = grid.near_line_every(&ordered.points, &line, u, band, 0.1, every);
            found.sort_unstable();
            let brute: Vec<u32> = (0..ordered.points.len() as u32)
                .filter(|&i| {
                    let p = ordered.points[i as usize];
                    let pu = line.u([p[0], p[1]]);
                    let near = line.dist([p[0], p[1]]).abs() <= band && pu >= u[0] && pu <= u[1];
                    near && i % every == 0
                })
                .collect();
            assert!(brute.len() > 30, "band {band}: {} points", brute.len());
            assert_eq!(found, brute, "band {band}, every {every}");
        }
    }
}
