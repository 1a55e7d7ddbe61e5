//! Coverage: how many stored points fall in each cell of the plan, story
//! by story, so the crew sees where the scan has not reached yet. The
//! store counts points per coarse 3-D cell as they arrive (O(1) each);
//! a story's grid is the sum of the cells between its floor and its
//! ceiling, built when a plan is published.

use rustc_hash::FxHashMap;
use serde::Serialize;

use crate::fit::cells::floor_i32;
use crate::fit::{FloorSource, PlanStory};

/// Edge of a coverage cell, m: finer than a room, coarser than the noise.
pub const CELL: f64 = 0.25;
/// A story's grid has at most this many cells; larger sites get coarser
/// cells (doubled until it fits) so a message stays small.
const MAX_CELLS: usize = 1 << 18;
/// Points this far above a story's ceiling still count for it: the
/// ceiling's own returns scatter around its height.
const CEILING_MARGIN: f64 = 0.15;

/// Points per `CELL`-sized cube.
#[derive(Debug, Default, Clone)]
pub struct Counts {
    cells: FxHashMap<[i32; 3], u32>,
}

impl Counts {
    /// Counts `points`. Points of a scan line arrive in order, so runs in
    /// one cell are counted first and the map is touched once per run.
    pub fn add(&mut self, points: impl IntoIterator<Item = [f64; 3]>) {
        let mut run: Option<([i32; 3], u32)> = None;
        for p in points {
            let key = p.map(|v| floor_i32(v / CELL));
            match &mut run {
                Some((k, n)) if *k == key => *n += 1,
                _ => {
                    if let Some((k, n)) = run.replace((key, 1)) {
                        *self.cells.entry(k).or_insert(0) += n;
                    }
                }
            }
        }
        if let Some((k, n)) = run {
            *self.cells.entry(k).or_insert(0) += n;
        }
    }

    /// The grid of every story of `stories` (lowest first). Their height
    /// ranges do not overlap, so no point counts twice.
    pub fn grids(&self, stories: &[PlanStory]) -> Vec<StoryCoverage> {
        let mut below = f64::NEG_INFINITY;
        stories
            .iter()
            .map(|s| {
                // A seen floor, or the lowest an inferred one may be.
                let floor = match s.floor_source {
                    FloorSource::Seen => s.floor_z,
                    FloorSource::Inferred => s.floor_range[0],
                };
                let top = s.ceiling_z + CEILING_MARGIN;
                let grid = self.grid(s.index, floor.max(below), top);
                below = top;
                grid
            })
            .collect()
    }

    /// Cells whose centre height is within `[z0, z1)`, summed over height.
    fn grid(&self, index: usize, z0: f64, z1: f64) -> StoryCoverage {
        let inside = |k: &[i32; 3]| {
            let z = (k[2] as f64 + 0.5) * CELL;
            z >= z0 && z < z1
        };
        let mut lo = [i32::MAX; 2];
        let mut hi = [i32::MIN; 2];
        for k in self.cells.keys().filter(|k| inside(k)) {
            lo = [lo[0].min(k[0]), lo[1].min(k[1])];
            hi = [hi[0].max(k[0]), hi[1].max(k[1])];
        }
        if lo[0] > hi[0] {
            return StoryCoverage {
                story: index,
                cell: CELL,
                origin: [0.0, 0.0],
                columns: 0,
                rows: 0,
                max: 0,
                counts: Vec::new(),
            };
        }
        // Coarser cells until the grid is small enough.
        let mut factor = 1i64;
        let span = |f: i64, a: i32, b: i32| (b as i64).div_euclid(f) - (a as i64).div_euclid(f) + 1;
        while (span(factor, lo[0], hi[0]) * span(factor, lo[1], hi[1])) as usize > MAX_CELLS {
            factor *= 2;
        }
        let (c0, r0) = (
            (lo[0] as i64).div_euclid(factor),
            (lo[1] as i64).div_euclid(factor),
        );
        let columns = span(factor, lo[0], hi[0]) as usize;
        let rows = span(factor, lo[1], hi[1]) as usize;
        let mut counts = vec![0u32; columns * rows];
        for (k, n) in self.cells.iter().filter(|(k, _)| inside(k)) {
            let c = (k[0] as i64).div_euclid(factor) - c0;
            let r = (k[1] as i64).div_euclid(factor) - r0;
            let slot = &mut counts[r as usize * columns + c as usize];
            *slot = slot.saturating_add(*n);
        }
        let cell = CELL * factor as f64;
        StoryCoverage {
            story: index,
            cell,
            origin: [c0 as f64 * cell, r0 as f64 * cell],
            columns,
            rows,
            max: counts.iter().copied().max().unwrap_or(0),
            counts,
        }
    }
}

/// One story's points per plan cell (protocol/client.md, COVERAGE).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StoryCoverage {
    pub story: usize,
    /// Edge of a cell, m.
    pub cell: f64,
    /// Plan coordinates of the corner of cell (0, 0), its lowest x and y.
    pub origin: [f64; 2],
    pub columns: usize,
    pub rows: usize,
    pub max: u32,
    /// Row by row from the lowest y, `columns` per row.
    pub counts: Vec<u32>,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A story with its floor seen, or inferred 2.3 to 4 m under the ceiling.
    fn story(index: usize, floor_z: Option<f64>, ceiling_z: f64) -> PlanStory {
        let (floor_source, floor_range) = match floor_z {
            Some(z) => (FloorSource::Seen, [z, z]),
            None => (FloorSource::Inferred, [ceiling_z - 4.0, ceiling_z - 2.3]),
        };
        PlanStory {
            index,
            ceiling_z,
            ceiling_source: FloorSource::Seen,
            ceiling_range: None,
            floor_z: floor_z.unwrap_or((floor_range[0] + floor_range[1]) / 2.0),
            floor_source,
            floor_range,
        }
    }

    #[test]
    fn each_story_counts_the_points_between_its_floor_and_ceiling() {
        let mut c = Counts::default();
        c.add([
            [0.1, 0.1, 1.0],
            [0.12, 0.1, 1.0], // a run in one cell
            [0.2, 0.1, 2.9],  // at the ceiling of the ground floor
            [1.1, 0.6, 1.0],
            [0.1, 0.1, 1.0], // back in the first cell
        ]);
        c.add([[1.1, 0.6, 4.5]]); // upstairs
        let g = c.grids(&[story(0, Some(0.0), 2.9), story(1, None, 5.8)]);
        assert_eq!((g[0].columns, g[0].rows), (5, 3));
        assert_eq!(g[0].origin, [0.0, 0.0]);
        assert_eq!(g[0].counts[0], 4);
        assert_eq!(g[0].counts[2 * 5 + 4], 1);
        assert_eq!(g[0].counts.iter().sum::<u32>(), 5);
        assert_eq!(g[0].max, 4);
        // The upper story starts where the lower one's range ends.
        assert_eq!(
            (g[1].columns, g[1].rows, g[1].counts.clone()),
            (1, 1, vec![1])
        );
        assert_eq!(g[1].origin, [1.0, 0.5]);
    }

    #[test]
    fn negative_coordinates_have_their_own_cells() {
        let mut c = Counts::default();
        c.add([[-0.1, -0.1, 1.0], [0.1, 0.1, 1.0]]);
        let g = c.grids(&[story(0, Some(0.0), 3.0)]);
        assert_eq!((g[0].columns, g[0].rows), (2, 2));
        assert_eq!(g[0].origin, [-CELL, -CELL]);
        assert_eq!(g[0].counts, vec![1, 0, 0, 1]);
    }

    #[test]
    fn a_vast_site_gets_coarser_cells_not_a_vast_message() {
        let mut c = Counts::default();
        c.add([[0.0, 0.0, 1.0], [1000.0, 1000.0, 1.0]]);
        let g = &c.grids(&[story(0, Some(0.0), 3.0)])[0];
        assert!(g.columns * g.rows <= MAX_CELLS);
        assert!(g.cell > CELL);
        assert_eq!(g.counts.iter().sum::<u32>(), 2);
    }

    #[test]
    fn a_story_with_no_points_has_an_empty_grid() {
        let c = Counts::default();
        let g = &c.grids(&[story(0, Some(0.0), 3.0)])[0];
        assert_eq!((g.columns, g.rows, g.counts.len()), (0, 0, 0));
    }
}
