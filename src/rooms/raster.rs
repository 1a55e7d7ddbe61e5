//! A polygon rasterised into small square cells, each inside, outside or
//! on its boundary, so that telling whether a point lies in a room costs
//! a lookup for nearly every point and a polygon test only near the
//! edges. Counting a room's returns among ten million points took seconds
//! with a polygon test per point.

use geo::{Coord, MultiPolygon};

/// The finest cell, metres: wall faces' returns lie 10 cm inside a
/// catchment's edge, in cells wholly inside it.
const FINEST: f64 = 0.05;
/// At most this many cells (a 50 m square at [`FINEST`]); larger rooms
/// get coarser cells.
const MAX_CELLS: f64 = 1.0e6;

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Cell {
    Outside,
    Inside,
    /// An edge passes through it: test the point itself.
    Boundary,
}

pub struct Raster {
    lo: [f64; 2],
    size: f64,
    nx: usize,
    ny: usize,
    cells: Vec<Cell>,
}

impl Raster {
    /// `shape` over its plan box `[lo, hi]`.
    pub fn new(shape: &MultiPolygon, lo: [f64; 2], hi: [f64; 2]) -> Raster {
        let (w, h) = ((hi[0] - lo[0]).max(0.0), (hi[1] - lo[1]).max(0.0));
        let size = FINEST.max((w * h / MAX_CELLS).sqrt());
        // One spare cell each way: a point on `hi` still has a cell.
        let nx = (w / size) as usize + 2;
        let ny = (h / size) as usize + 2;
        let mut raster = Raster {
            lo,
            size,
            nx,
            ny,
            cells: vec![Cell::Outside; nx * ny],
        };
        let edges: Vec<[Coord; 2]> = shape
            .0
            .iter()
            .flat_map(|p| std::iter::once(p.exterior()).chain(p.interiors()))
            .flat_map(|ring| ring.lines().map(|l| [l.start, l.end]))
            .collect();
        raster.fill(&edges);
        for e in &edges {
            raster.mark_boundary(e);
        }
        raster
    }

    /// What the cell under `q` is; `Outside` beyond the raster.
    pub fn at(&self, q: [f64; 2]) -> Cell {
        let i = ((q[0] - self.lo[0]) / self.size).floor();
        let j = ((q[1] - self.lo[1]) / self.size).floor();
        if i < 0.0 || j < 0.0 || i >= self.nx as f64 || j >= self.ny as f64 {
            return Cell::Outside;
        }
        self.cells[j as usize * self.nx + i as usize]
    }

    /// Cells whose centre is inside (even-odd over every ring), row by
    /// row along the row's centre line.
    fn fill(&mut self, edges: &[[Coord; 2]]) {
        let mut crossings = Vec::new();
        for j in 0..self.ny {
            let y = self.lo[1] + (j as f64 + 0.5) * self.size;
            crossings.clear();
            crossings.extend(
                edges
                    .iter()
                    .filter(|[a, b]| (a.y <= y) != (b.y <= y))
                    .map(|[a, b]| a.x + (y - a.y) * (b.x - a.x) / (b.y - a.y)),
            );
            crossings.sort_by(f64::total_cmp);
            for pair in crossings.chunks_exact(2) {
                // Cells whose centre lies between the two crossings.
                let first = ((pair[0] - self.lo[0]) / self.size - 0.5).ceil().max(0.0) as usize;
                let last = ((pair[1] - self.lo[0]) / self.size - 0.5).floor();
                if last < 0.0 {
                    continue;
                }
                let last = (last as usize).min(self.nx - 1);
                for i in first..=last {
                    self.cells[j * self.nx + i] = Cell::Inside;
                }
            }
        }
    }

    /// Every cell the edge `a`-`b` touches (a little more, never less):
    /// column by column, the rows its stretch in that column spans.
    fn mark_boundary(&mut self, [a, b]: &[Coord; 2]) {
        const SLACK: f64 = 1e-6;
        let (a, b) = if a.x <= b.x { (a, b) } else { (b, a) };
        let column = |x: f64| ((x - self.lo[0]) / self.size).floor();
        let row = |y: f64| ((y - self.lo[1]) / self.size).floor();
        let y_at = |x: f64| {
            if b.x - a.x > 0.0 {
                a.y + (x.clamp(a.x, b.x) - a.x) * (b.y - a.y) / (b.x - a.x)
            } else {
                a.y
            }
        };
        let (i0, i1) = (column(a.x - SLACK), column(b.x + SLACK));
        let mut i = i0;
        while i <= i1 {
            let x0 = self.lo[0] + i * self.size;
            let (y0, y1) = (y_at(x0), y_at(x0 + self.size));
            let (y0, y1) = if a.x == b.x { (a.y, b.y) } else { (y0, y1) };
            let (j0, j1) = (row(y0.min(y1) - SLACK), row(y0.max(y1) + SLACK));
            let mut j = j0;
            while j <= j1 {
                if i >= 0.0 && j >= 0.0 && (i as usize) < self.nx && (j as usize) < self.ny {
                    self.cells[j as usize * self.nx + i as usize] = Cell::Boundary;
                }
                j += 1.0;
            }
            i += 1.0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use geo::{Contains, Polygon, Rotate};

    fn square_with_a_hole() -> MultiPolygon {
        let outer = vec![(0.0, 0.0), (4.0, 0.0), (4.0, 3.0), (0.0, 3.0), (0.0, 0.0)];
        let hole = vec![(1.0, 1.0), (2.0, 1.0), (2.0, 2.0), (1.0, 2.0), (1.0, 1.0)];
        MultiPolygon(vec![Polygon::new(outer.into(), vec![hole.into()])])
    }

    /// Every cell the raster calls inside or outside agrees with the
    /// polygon test at points all over it, for a rotated shape with a hole.
    #[test]
    fn a_cell_that_is_not_on_the_boundary_is_wholly_inside_or_outside() {
        let shape = square_with_a_hole().rotate_around_point(23.7, (2.0, 1.5).into());
        let raster = Raster::new(&shape, [-1.5, -1.5], [5.5, 4.5]);
        let (mut inside, mut outside) = (0, 0);
        for a in 0..700 {
            for b in 0..600 {
                let q = [
                    -1.5 + a as f64 * 0.01 + 0.003,
                    -1.5 + b as f64 * 0.01 + 0.007,
                ];
                let truth = shape.contains(&Coord { x: q[0], y: q[1] });
                match raster.at(q) {
                    Cell::Inside => {
                        assert!(truth, "{q:?} called inside");
                        inside += 1;
                    }
                    Cell::Outside => {
                        assert!(!truth, "{q:?} called outside");
                        outside += 1;
                    }
                    Cell::Boundary => {}
                }
            }
        }
        // Nearly every point is decided by its cell.
        assert!(
            inside + outside > 700 * 600 * 9 / 10,
            "{inside} + {outside}"
        );
    }

    #[test]
    fn points_beyond_the_box_are_outside() {
        let raster = Raster::new(&square_with_a_hole(), [0.0, 0.0], [4.0, 3.0]);
        assert_eq!(raster.at([-0.5, 1.0]), Cell::Outside);
        assert_eq!(raster.at([9.0, 1.0]), Cell::Outside);
        assert_eq!(raster.at([3.0, 2.5]), Cell::Inside);
        assert_eq!(raster.at([1.5, 1.5]), Cell::Outside);
    }
}
