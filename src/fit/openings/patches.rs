//! Crossings into patches: the cells of a wall's (u, z) grid that beams
//! crossed, in connected sets bounded by their extreme crossings, and
//! stripes a few scanner columns wide joined into one.

use super::{Crossing, GRID, MIN_OPENING};
use crate::fit::walls::Wall;

/// Stripes of crossings this far apart along a wall, or less, are one
/// opening crossed by a few scanner columns ([`stripes_joined`]).
const STRIPE_GAP: f64 = 0.35;
/// The pieces of one scanner column up a wall, this far apart or less,
/// are one: its rows farther apart than the grid's cells at long range.
/// Less than an opening's least size lies between them.
const ROW_GAP: f64 = MIN_OPENING;
/// The patches of crossings on wall `w` over `u` (its own, or a stretch
/// of its line past an end): connected cells of its (u, z) grid, bounded
/// by the extreme crossings they hold, stripes joined.
pub(super) fn patches(w: &Wall, u: [f64; 2], crossings: &[&Crossing]) -> Vec<Patch> {
    let nu = (((u[1] - u[0]) / GRID).ceil() as usize).max(1);
    let nz = (((w.z_max() - w.z_min()) / GRID).ceil() as usize).max(1);
    let cell = |c: &Crossing| {
        let iu = (((c.u - u[0]) / GRID).max(0.0) as usize).min(nu - 1);
        let iz = (((c.z - w.z_min()) / GRID).max(0.0) as usize).min(nz - 1);
        iz * nu + iu
    };
    let mut grid = vec![false; nu * nz];
    for c in crossings {
        grid[cell(c)] = true;
    }
    let label = components(&grid, nu, nz);
    let count = label.iter().flatten().max().map_or(0, |m| m + 1);
    // Extremes per component: u_min, u_max, z_min, z_max.
    let none = [
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    let mut ext = vec![none; count];
    let mut depths: Vec<Vec<f32>> = vec![Vec::new(); count];
    for c in crossings {
        if let Some(l) = label[cell(c)] {
            let e = &mut ext[l];
            *e = [e[0].min(c.u), e[1].max(c.u), e[2].min(c.z), e[3].max(c.z)];
            depths[l].push(c.depth);
        }
    }
    stripes_joined(ext, depths)
}

/// Stripes of crossings joined: a door in a partition seen slantwise
/// through a window is crossed by a few scanner columns, each a stripe a
/// beam's width wide with 20 to 30 cm between them, not one patch. A
/// component narrower than an opening joins its neighbour along the wall
/// when no more than [`STRIPE_GAP`] lies between them and they share
/// most of their heights. Wide patches (windows seen face on) never join
/// one another: the pier between two windows stays. First, the pieces of
/// one column up the wall join ([`ROW_GAP`]).
fn stripes_joined(ext: Vec<[f64; 4]>, depths: Vec<Vec<f32>>) -> Vec<Patch> {
    let mut parts: Vec<Patch> = ext
        .into_iter()
        .zip(depths)
        .map(|(extent, depths)| Patch {
            wide: !narrow(&extent),
            extent,
            depths,
            parts: 1,
        })
        .collect();
    parts.sort_by(|a, b| a.extent[0].total_cmp(&b.extent[0]));
    // One scanner column's rows, farther apart than the grid's cells.
    let parts = joined_where(parts, |o, e| {
        let column = e[0] - o[1] <= GRID && o[0] - e[1] <= GRID;
        let gap = o[2].max(e[2]) - o[3].min(e[3]);
        narrow(o) && narrow(e) && column && gap <= ROW_GAP
    });
    joined_where(parts, |o, e| {
        let shared = o[3].min(e[3]) - o[2].max(e[2]);
        (narrow(o) || narrow(e))
            && e[0] - o[1] <= STRIPE_GAP
            && shared >= 0.5 * (o[3] - o[2]).min(e[3] - e[2])
    })
}

/// `parts` (sorted along the wall) with each joined to the last one
/// before it that `joins` (its extent, then the part's).
fn joined_where(parts: Vec<Patch>, joins: impl Fn(&[f64; 4], &[f64; 4]) -> bool) -> Vec<Patch> {
    let mut out: Vec<Patch> = Vec::new();
    for p in parts {
        let e = p.extent;
        match out.iter().rposition(|o| joins(&o.extent, &e)) {
            Some(k) => {
                let o = &mut out[k];
                let x = o.extent;
                o.extent = [
                    x[0].min(e[0]),
                    x[1].max(e[1]),
                    x[2].min(e[2]),
                    x[3].max(e[3]),
                ];
                o.depths.extend(p.depths);
                o.parts += p.parts;
                o.wide |= p.wide;
            }
            None => out.push(p),
        }
    }
    out
}

/// Crossings of one opening: `[u_min, u_max, z_min, z_max]`, how far
/// behind the wall their beams ended, of how many components it was
/// joined ([`stripes_joined`]) and whether one was as wide as an opening.
pub(super) struct Patch {
    pub extent: [f64; 4],
    pub depths: Vec<f32>,
    parts: u32,
    wide: bool,
}

impl Patch {
    /// Joined of stripes only: crossed by a few scanner columns.
    pub fn stripes(&self) -> bool {
        self.parts > 1 && !self.wide
    }

    /// Narrower than an opening: seen through at a slant, if at all.
    pub fn narrow(&self) -> bool {
        narrow(&self.extent)
    }
}

/// Crossings over `[u_min, u_max, ..]` narrower than an opening.
fn narrow(e: &[f64; 4]) -> bool {
    e[1] - e[0] < MIN_OPENING
}

/// Labels of the 4-connected components of set cells.
fn components(grid: &[bool], nu: usize, nz: usize) -> Vec<Option<usize>> {
    let mut label = vec![None; grid.len()];
    let mut next = 0;
    for start in 0..grid.len() {
        if !grid[start] || label[start].is_some() {
            continue;
        }
        let mut stack = vec![start];
        label[start] = Some(next);
        while let Some(c) = stack.pop() {
            let (u, z) = (c % nu, c / nu);
            let mut push = |n: usize| {
                if grid[n] && label[n].is_none() {
                    label[n] = Some(next);
                    stack.push(n);
                }
            };
            if u > 0 {
                push(c - 1);
            }
            if u + 1 < nu {
                push(c + 1);
            }
            if z > 0 {
                push(c - nu);
            }
            if z + 1 < nz {
                push(c + nu);
            }
        }
        next += 1;
    }
    label
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Components of crossings, `[u_min, u_max, z_min, z_max]`, each with
    /// its beams ending 2 m behind the wall.
    fn joined(ext: &[[f64; 4]]) -> Vec<Patch> {
        let depths = ext.iter().map(|_| vec![2.0f32; 10]).collect();
        stripes_joined(ext.to_vec(), depths)
    }

    #[test]
    fn a_door_crossed_by_a_few_scanner_columns_is_one_opening() {
        // Four columns 23 cm apart through a 0.9 m door seen slantwise.
        let stripes: Vec<[f64; 4]> = (0..4)
            .map(|k| {
                let u = 4.47 + 0.23 * k as f64;
                [u, u, 0.78 + 0.01 * k as f64, 2.06]
            })
            .collect();
        let p = joined(&stripes);
        assert_eq!(p.len(), 1);
        assert!((p[0].extent[1] - p[0].extent[0] - 0.69).abs() < 1e-9);
        assert!(p[0].stripes() && p[0].depths.len() == 40);
    }

    #[test]
    fn a_scanner_column_whose_rows_are_farther_apart_than_the_cells_is_one_stripe() {
        // One column through a door at long range, its rows 12 cm apart:
        // three components up the wall, and another column 50 cm on.
        let p = joined(&[
            [10.11, 10.11, 0.68, 1.13],
            [10.11, 10.11, 1.25, 1.93],
            [10.11, 10.11, 2.04, 2.04],
            [10.61, 10.61, 0.66, 2.05],
        ]);
        assert_eq!(p.len(), 2);
        assert_eq!(p[0].extent, [10.11, 10.11, 0.68, 2.04]);
        assert!(p[0].stripes());
        // A window over a door is no column: they stay apart.
        let p = joined(&[[2.0, 2.9, 0.0, 2.1], [2.0, 2.9, 2.3, 2.6]]);
        assert_eq!(p.len(), 2);
    }

    #[test]
    fn two_windows_seen_face_on_keep_the_pier_between_them() {
        let p = joined(&[[1.0, 2.0, 0.9, 2.2], [2.3, 3.3, 0.9, 2.2]]);
        assert_eq!(p.len(), 2);
        // A fragment beside a window joins it; the window is no stripes.
        let p = joined(&[[1.0, 2.0, 0.9, 2.2], [2.1, 2.12, 1.0, 2.1]]);
        assert_eq!(p.len(), 1);
        assert!(!p[0].stripes());
        // Stripes at other heights (a sill's edge, a head's) stay apart.
        let p = joined(&[[1.0, 1.0, 0.9, 2.2], [1.2, 1.2, 2.5, 2.9]]);
        assert_eq!(p.len(), 2);
    }
}
