//! Where a wall's face has points: a dense grid over its (u, z) extent,
//! for the questions asked of many beams (is the facade solid where this
//! beam met it? was the wall seen under this opening?).

use super::FitInput;
use super::walls::Wall;

/// Cells of a wall's face that hold at least one of its points.
pub struct FaceGrid {
    u0: f64,
    z0: f64,
    cell: f64,
    nu: usize,
    nz: usize,
    cells: Vec<bool>,
}

impl FaceGrid {
    pub fn of(input: &FitInput, w: &Wall, cell: f64) -> FaceGrid {
        let (u0, z0) = (w.u[0], w.z_min());
        let nu = ((w.length() / cell).ceil() as usize).max(1);
        let nz = (((w.z_max() - z0) / cell).ceil() as usize).max(1);
        let mut g = FaceGrid {
            u0,
            z0,
            cell,
            nu,
            nz,
            cells: vec![false; nu * nz],
        };
        for &i in &w.inliers {
            let p = input.points[i as usize];
            if let Some(k) = g.index(w.line.u([p[0], p[1]]), p[2]) {
                g.cells[k] = true;
            }
        }
        g
    }

    fn index(&self, u: f64, z: f64) -> Option<usize> {
        let (cu, cz) = ((u - self.u0) / self.cell, (z - self.z0) / self.cell);
        // A point on the far edge belongs to the last cell.
        let (iu, iz) = (
            cu.floor().min(self.nu as f64 - 1.0),
            cz.floor().min(self.nz as f64 - 1.0),
        );
        (iu >= 0.0 && iz >= 0.0).then(|| iz as usize * self.nu + iu as usize)
    }

    /// The face has points at (u, z).
    pub fn at(&self, u: f64, z: f64) -> bool {
        let inside =
            u <= self.u0 + self.nu as f64 * self.cell && z <= self.z0 + self.nz as f64 * self.cell;
        inside && self.index(u, z).is_some_and(|k| self.cells[k])
    }

    /// The box `u` by `z` in whole cells: columns, rows, and whether the
    /// face has points in cell (column, row).
    fn in_box(&self, u: [f64; 2], z: [f64; 2]) -> (usize, usize, impl Fn(usize, usize) -> bool) {
        let steps = |a: f64, b: f64| (((b - a) / self.cell).ceil() as usize).max(1);
        let at = move |c: usize, r: usize| {
            let cu = u[0] + (c as f64 + 0.5) * self.cell;
            self.at(cu, z[0] + (r as f64 + 0.5) * self.cell)
        };
        (steps(u[0], u[1]), steps(z[0], z[1]), at)
    }

    /// Of the cells over `u` by `z`, the share with points.
    pub fn share_of_cells_seen(&self, u: [f64; 2], z: [f64; 2]) -> f64 {
        let (cols, rows, at) = self.in_box(u, z);
        let seen = (0..cols)
            .flat_map(|c| (0..rows).map(move |r| (c, r)))
            .filter(|&(c, r)| at(c, r))
            .count();
        seen as f64 / (cols * rows) as f64
    }

    /// Of the columns over `u`, the share with points somewhere in `z`.
    pub fn share_seen(&self, u: [f64; 2], z: [f64; 2]) -> f64 {
        let (cols, rows, at) = self.in_box(u, z);
        let seen = (0..cols).filter(|&c| (0..rows).any(|r| at(c, r))).count();
        seen as f64 / cols as f64
    }
}
