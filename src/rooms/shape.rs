//! Between the plan's `[x, y]` rings and `geo`'s polygons.

use geo::{
    BoundingRect, Buffer, Contains, Coord, Distance, Euclidean, LineString, MultiPolygon, Orient,
    Polygon, orient::Direction,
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

/// Where the line `o + s d` meets the line through `a` and `b` at
/// `a + u (b - a)`: `(s, u)`; None where they run parallel.
pub fn crossing(o: [f64; 2], d: [f64; 2], a: [f64; 2], b: [f64; 2]) -> Option<(f64, f64)> {
    let e = [b[0] - a[0], b[1] - a[1]];
    let denom = d[0] * e[1] - d[1] * e[0];
    if denom.abs() < 1e-12 {
        return None;
    }
    let w = [a[0] - o[0], a[1] - o[1]];
    let s = (w[0] * e[1] - w[1] * e[0]) / denom;
    let u = (w[0] * d[1] - w[1] * d[0]) / denom;
    Some((s, u))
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

    /// The axis nearest `d`, a direction in the project frame: its index,
    /// the unit direction along it `d`'s way, and the tangent of the
    /// angle between them.
    pub fn snapped(&self, d: [f64; 2]) -> (usize, [f64; 2], f64) {
        let q = self.uv(d);
        let k = usize::from(q[1].abs() > q[0].abs());
        let mut e = [0.0; 2];
        e[k] = q[k].signum();
        (k, self.world(e), q[1 - k].abs() / q[k].abs().max(1e-12))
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

/// How far a room's catchment reaches past its edges, metres: its walls'
/// faces, within a few noise sigmas.
const GROWN: f64 = 0.1;

/// A room grown by 10 cm (its walls' faces inside), for counting the
/// returns in it.
pub struct Catchment {
    grown: MultiPolygon,
    raster: Raster,
    /// The room itself, counterclockwise: what lies between it and
    /// `grown` is its walls' faces.
    room: Polygon,
    lo: [f64; 2],
    hi: [f64; 2],
    /// Heights counted.
    z: [f64; 2],
}

impl Catchment {
    /// The returns of `p` between heights `z`, and on its walls' faces.
    pub fn new(p: &Polygon, z: [f64; 2]) -> Catchment {
        let grown = p.buffer(GROWN);
        let (lo, hi) = match grown.bounding_rect() {
            Some(r) => ([r.min().x, r.min().y], [r.max().x, r.max().y]),
            None => ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]),
        };
        let raster = Raster::new(&grown, lo, hi);
        Catchment {
            grown,
            raster,
            room: p.orient(Direction::Default),
            lo,
            hi,
            z,
        }
    }

    /// Its plan box, `(lo, hi)`.
    pub fn bounds(&self) -> ([f64; 2], [f64; 2]) {
        (self.lo, self.hi)
    }

    /// Of `q`, a return the catchment holds of a beam from `scanner`:
    /// the direction of the room's edge nearest it, if `q` lies on the
    /// room's walls' faces (outside the room) and the beam came from
    /// beyond that edge, so that it hit the wall's other face or its
    /// openings' reveals, not the face the room sees.
    pub fn faced_from_beyond(&self, q: [f64; 3], scanner: [f64; 3]) -> Option<[f64; 2]> {
        let c = Coord { x: q[0], y: q[1] };
        let rings = std::iter::once(self.room.exterior()).chain(self.room.interiors());
        let (gap, edge) = rings
            .flat_map(|r| r.lines())
            .map(|l| (Euclidean.distance(&geo::Point(c), &l), l))
            .min_by(|a, b| a.0.total_cmp(&b.0))?;
        let d = edge.end - edge.start;
        let len = d.x.hypot(d.y);
        // Rings counterclockwise, holes clockwise: the room is on the
        // left of every edge.
        let left = |p: Coord| {
            let r = p - edge.start;
            d.x * r.y - d.y * r.x > 0.0
        };
        let beyond = gap <= GROWN
            && !left(c)
            && !left(Coord {
                x: scanner[0],
                y: scanner[1],
            });
        (beyond && len > 0.0).then(|| [d.x / len, d.y / len])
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_return_on_a_walls_face_is_the_rooms_only_if_its_beam_came_from_the_room() {
        // A room 10 x 4.85 m under a corridor wall whose corridor face is
        // at y = 5 (15 cm assumed thick), seen from a tripod at the
        // corridor's end: a noisy return 8 cm short of that face, in the
        // room's catchment, came from beyond the room's top edge.
        let room = polygon(&[[0.3, 0.3], [10.0, 0.3], [10.0, 4.85], [0.3, 4.85]]);
        let c = Catchment::new(&room, [0.0, 3.0]);
        let corridor_end = [-4.0, 6.0, 1.5];
        let spill = [8.0, 4.92, 1.5];
        assert!(c.holds(spill));
        let d = c.faced_from_beyond(spill, corridor_end).unwrap();
        assert!(d[1].abs() < 1e-9, "{d:?}");
        // The facade's inner face under it, seen across the room.
        assert_eq!(c.faced_from_beyond([4.0, 0.25, 1.0], corridor_end), None);
        // Inside the room, any beam's return is the room's.
        assert_eq!(c.faced_from_beyond([5.0, 2.0, 2.9], corridor_end), None);
    }
}
