//! Between the plan's `[x, y]` rings and `geo`'s polygons.

use geo::{
    BoundingRect, Buffer, Contains, Coord, LineString, MultiPolygon, Orient, Polygon,
    orient::Direction,
};

use super::raster::{Cell, Raster};

/// The polygon of the ring `ring` (closed or not).
pub fn polygon(ring: &[[f64; 2]]) -> Polygon {
    Polygon::new(
        LineString::from(ring.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>()),
        vec![],
    )
}

/// A polygon's outer ring, counter-clockwise, not closed.
pub fn ring(p: &Polygon) -> Vec<[f64; 2]> {
    let p = p.orient(Direction::Default);
    let mut ring: Vec<[f64; 2]> = p.exterior().0.iter().map(|c| [c.x, c.y]).collect();
    ring.pop();
    ring
}

/// A room grown by 10 cm (its walls' faces inside), for counting the
/// returns in it.
pub struct Catchment {
    grown: MultiPolygon,
    raster: Raster,
    lo: [f64; 2],
    hi: [f64; 2],
    /// Heights counted.
    z: [f64; 2],
}

impl Catchment {
    /// The returns of `p` between heights `z`, and on its walls' faces.
    pub fn new(p: &Polygon, z: [f64; 2]) -> Catchment {
        let grown = p.buffer(0.1);
        let (lo, hi) = match grown.bounding_rect() {
            Some(r) => ([r.min().x, r.min().y], [r.max().x, r.max().y]),
            None => ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]),
        };
        let raster = Raster::new(&grown, lo, hi);
        Catchment {
            grown,
            raster,
            lo,
            hi,
            z,
        }
    }

    /// Its plan box, `(lo, hi)`.
    pub fn bounds(&self) -> ([f64; 2], [f64; 2]) {
        (self.lo, self.hi)
    }

    pub fn holds(&self, q: [f64; 3]) -> bool {
        (self.z[0]..=self.z[1]).contains(&q[2])
            && (self.lo[0]..=self.hi[0]).contains(&q[0])
            && (self.lo[1]..=self.hi[1]).contains(&q[1])
            && match self.raster.at([q[0], q[1]]) {
                Cell::Inside => true,
                Cell::Outside => false,
                Cell::Boundary => self.grown.contains(&Coord { x: q[0], y: q[1] }),
            }
    }
}
