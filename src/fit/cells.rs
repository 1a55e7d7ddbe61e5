//! The plan-view grid every default-method stage shares: points bucketed
//! into small xy cells (sorted once, no per-cell allocation), which cells
//! hold vertical evidence (points stacked over a height), a kiddo tree over
//! cell centroids for neighbourhood queries, and the Hough transform that
//! proposes wall lines from the vertical cells.

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;

use super::Params;
use super::line::Line;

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

pub struct Grid {
    /// Point indices, grouped by cell.
    pub order: Vec<u32>,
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

impl Grid {
    pub fn build(points: &[[f64; 3]], cell: f64) -> Grid {
        let z0 = points.iter().map(|p| p[2]).fold(f64::INFINITY, f64::min);
        let key = |p: &[f64; 3]| -> u64 {
            let ix = (p[0] / cell).floor() as i64 + (1 << 31);
            let iy = (p[1] / cell).floor() as i64 + (1 << 31);
            ((ix as u64) << 32) | (iy as u64 & 0xffff_ffff)
        };
        let mut keyed: Vec<(u64, u32)> = points
            .par_iter()
            .enumerate()
            .map(|(i, p)| (key(p), i as u32))
            .collect();
        keyed.par_sort_unstable();
        let mut cells = Vec::new();
        let mut start = 0;
        while start < keyed.len() {
            let k = keyed[start].0;
            let mut end = start;
            let (mut sx, mut sy, mut bits) = (0.0, 0.0, 0u128);
            while end < keyed.len() && keyed[end].0 == k {
                let p = points[keyed[end].1 as usize];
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
        let centroids: Vec<[f64; 2]> = cells.iter().map(|c| c.centroid).collect();
        let tree = ImmutableKdTree::new_from_slice(&centroids).ok();
        Grid {
            order: keyed.into_iter().map(|(_, i)| i).collect(),
            cells,
            tree,
        }
    }

    pub fn points_of(&self, cell: &Cell) -> &[u32] {
        &self.order[cell.start as usize..(cell.start + cell.len) as usize]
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
        let Some(tree) = &self.tree else {
            return Vec::new();
        };
        const STATION: f64 = 1.0;
        let reach = band + cell;
        let radius2 = (STATION / 2.0).powi(2) + reach * reach;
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
                for &i in self.points_of(c) {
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
        let rhos = (2.0 * reach / rho_step) as usize + 2;
        let trig: Vec<(f64, f64)> = (0..THETA_STEPS)
            .map(|k| {
                let t = std::f64::consts::PI * k as f64 / THETA_STEPS as f64;
                (t.cos(), t.sin())
            })
            .collect();
        let bin = |c: &[f64; 2], (co, si): (f64, f64)| {
            (((c[0] * co + c[1] * si) + reach) / rho_step) as usize
        };
        let mut acc = vec![0u32; THETA_STEPS * rhos];
        let vote = |acc: &mut Vec<u32>, c: &[f64; 2], add: bool| {
            for (k, t) in trig.iter().enumerate() {
                let slot = &mut acc[k * rhos + bin(c, *t).min(rhos - 1)];
                *slot = if add {
                    *slot + 1
                } else {
                    slot.saturating_sub(1)
                };
            }
        };
        for c in &rel {
            vote(&mut acc, c, true);
        }
        let mut active = vec![true; rel.len()];
        let min_votes = ((params.min_wall_length / params.cell) / 2.0).ceil() as u32;
        let band = 1.5 * params.cell;
        let mut out = Vec::new();
        for _ in 0..rel.len() {
            let Some((best, &votes)) = acc
                .iter()
                .enumerate()
                .max_by_key(|(i, v)| (**v, std::cmp::Reverse(*i)))
            else {
                break;
            };
            if votes < min_votes {
                break;
            }
            let (k, r) = (best / rhos, best % rhos);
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
                acc[best] = 0;
                continue;
            }
            for &i in &members {
                vote(&mut acc, &rel[i], false);
                active[i] = false;
            }
            // Pieces along the line, split where the gap is too long.
            let mut us: Vec<f64> = members.iter().map(|&i| line.u(rel[i])).collect();
            us.sort_unstable_by(f64::total_cmp);
            let mut piece_start = us[0];
            for w in 0..us.len() {
                let last = w + 1 == us.len();
                if last || us[w + 1] - us[w] > params.max_gap {
                    if us[w] - piece_start >= params.min_wall_length * 0.5 {
                        let global = Line {
                            n: line.n,
                            d: line.d + line.n[0] * o[0] + line.n[1] * o[1],
                        };
                        let shift = global.u(o) - line.u([0.0, 0.0]);
                        out.push((global, [piece_start + shift, us[w] + shift]));
                    }
                    if !last {
                        piece_start = us[w + 1];
                    }
                }
            }
        }
        out
    }
}
