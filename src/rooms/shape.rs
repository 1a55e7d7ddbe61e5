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

/// The building's axes: `u` along the footprint's first edge, `v` across.
#[derive(Debug, Clone, Copy)]
pub struct Axes {
    pub axis: [f64; 2],
}

impl Axes {
    /// Along the footprint's first edge.
    pub fn of(footprint: &[[f64; 2]]) -> Axes {
        let (a, b) = (footprint[0], footprint[1]);
        let len = (b[0] - a[0]).hypot(b[1] - a[1]).max(1e-9);
        Axes {
            axis: [(b[0] - a[0]) / len, (b[1] - a[1]) / len],
        }
    }

    /// `q` in the axes: `[u, v]`.
    pub fn uv(&self, q: [f64; 2]) -> [f64; 2] {
        let a = self.axis;
        [q[0] * a[0] + q[1] * a[1], -q[0] * a[1] + q[1] * a[0]]
    }

    /// `[u, v]` back in the project frame.
    pub fn world(&self, uv: [f64; 2]) -> [f64; 2] {
        let a = self.axis;
        [uv[0] * a[0] - uv[1] * a[1], uv[0] * a[1] + uv[1] * a[0]]
    }

    /// Piece `p`'s extent along each axis, `[lo, hi]`.
    pub fn extent(&self, p: &Polygon) -> [[f64; 2]; 2] {
        let mut e = [[f64::INFINITY, f64::NEG_INFINITY]; 2];
        for c in &p.exterior().0 {
            let q = self.uv([c.x, c.y]);
            for k in 0..2 {
                e[k] = [e[k][0].min(q[k]), e[k][1].max(q[k])];
            }
        }
        e
    }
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
