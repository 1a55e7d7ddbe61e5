//! The ground around the building and what stands on it, from the scan:
//! where a tripod can go. Ground heights come from the lowest points near
//! a spot (or the current setup's ground when none were seen there);
//! obstacles are columns of points standing well above that ground
//! outside the footprint (trees, cars, bushes).

use rustc_hash::FxHashMap as HashMap;

use crate::fit::FitInput;

/// Ground and obstacle cells, metres.
const CELL: f64 = 1.0;
/// Points this far above the ground stand on it (not the ground itself)...
const STANDING: f64 = 0.4;
/// ...up to this height: above it, it is a roof or a canopy beyond reach.
const REACH: f64 = 6.0;
/// A cell needs this many standing points to be an obstacle.
const SOLID: usize = 5;

pub struct Site {
    /// Per cell: the low (5th percentile) height of its points.
    ground: HashMap<(i64, i64), f64>,
    /// Cells with something standing on them: centre, radius, top.
    pub obstacles: Vec<[f64; 4]>,
    /// The current setup's ground, and its height above it.
    pub base_ground: f64,
    pub height: f64,
}

fn key(x: f64, y: f64) -> (i64, i64) {
    ((x / CELL).floor() as i64, (y / CELL).floor() as i64)
}

impl Site {
    /// `inside` tells the building's footprint, whose points are no
    /// ground and no obstacle.
    pub fn new(input: &FitInput, scanner: [f64; 3], inside: impl Fn([f64; 2]) -> bool) -> Site {
        let mut cells: HashMap<(i64, i64), Vec<f64>> = HashMap::default();
        for p in &input.points {
            if !inside([p[0], p[1]]) {
                cells.entry(key(p[0], p[1])).or_default().push(p[2]);
            }
        }
        let mut ground = HashMap::default();
        let mut obstacles = Vec::new();
        for (k, zs) in &mut cells {
            zs.sort_by(f64::total_cmp);
            let low = zs[zs.len() / 20];
            ground.insert(*k, low);
            let standing: Vec<f64> = zs
                .iter()
                .copied()
                .filter(|z| *z > low + STANDING && *z < low + REACH)
                .collect();
            if standing.len() >= SOLID {
                let top = standing[standing.len() - 1];
                let c = [(k.0 as f64 + 0.5) * CELL, (k.1 as f64 + 0.5) * CELL];
                obstacles.push([c[0], c[1], CELL * 0.5, top]);
            }
        }
        // The setup's own cell and its neighbours: the lowest ground there.
        let (kx, ky) = key(scanner[0], scanner[1]);
        let near = (-2..=2)
            .flat_map(|i| (-2..=2).map(move |j| (kx + i, ky + j)))
            .filter_map(|c| ground.get(&c).copied())
            .fold(f64::INFINITY, f64::min);
        let base_ground = if near.is_finite() && scanner[2] - near < 5.0 {
            near
        } else {
            scanner[2] - 1.5
        };
        Site {
            ground,
            obstacles,
            base_ground,
            height: scanner[2] - base_ground,
        }
    }

    /// The ground under `p`: the lowest seen in its cell and the next,
    /// or the current setup's ground plane.
    pub fn ground_at(&self, p: [f64; 2]) -> f64 {
        let (kx, ky) = key(p[0], p[1]);
        let seen = (-1..=1)
            .flat_map(|i| (-1..=1).map(move |j| (kx + i, ky + j)))
            .filter_map(|c| self.ground.get(&c).copied())
            .fold(f64::INFINITY, f64::min);
        // Far below or above the setup's ground is a pit or a roof.
        if seen.is_finite() && (seen - self.base_ground).abs() < 2.0 {
            seen
        } else {
            self.base_ground
        }
    }

    /// Nothing stands within `clearance` of `p`.
    pub fn clear(&self, p: [f64; 2], clearance: f64) -> bool {
        self.obstacles
            .iter()
            .all(|o| (o[0] - p[0]).hypot(o[1] - p[1]) > o[2] + clearance)
    }
}
