//! What the scan shows of a piece of a story: the returns over it, and
//! the part of it they show. Along the building's axes a piece is cut
//! past its returns' extent by as much again, since what lies far past
//! what any return shows is not known to be this room (an unseen
//! partition may close it first), unless the pieces beside it were seen
//! that far: rooms side by side along a facade run as deep as one
//! another (the regularity of floor plans).

use std::f64::consts::FRAC_1_SQRT_2;

use geo::{Area, BooleanOps, Polygon};

use super::shape::{self, Axes, polygon};
use crate::cloud::Range;
use crate::fit::FitInput;
use crate::fit::cells::within_box;

/// A room reaches at least this far past the returns that show it (to
/// the wall they did not reach), metres.
const BEYOND_SEEN: f64 = 0.25;
/// Pieces narrower than this are corridors, which run on to the walls
/// that end them, metres: corridors are 1.2 to 2.4 m wide (building
/// codes' minimum widths to common office corridors); rooms are wider.
pub const CORRIDOR: f64 = 2.5;
/// Pieces side by side have at most a wall this thick between them,
/// metres (as `bands`' thickest wall).
const BETWEEN: f64 = 0.6;

/// The returns over a piece, in the building's axes (`u` along its first
/// footprint edge, `v` across).
pub struct Returns {
    /// The story's returns inside the piece or on its walls' faces.
    pub points: u64,
    /// Their extent, with every story's: `[u, v]`.
    seen: [Range; 2],
    /// The piece's extent: `[u, v]`.
    piece: [Range; 2],
}

impl Returns {
    /// The returns between heights `z` inside `p` or on its walls' faces;
    /// their extent counts the returns of every story (`building_z`, which
    /// holds `z`) over
    /// `p`: stories stack, and the story below often shows how deep the
    /// room above runs, where its walls stand. None without any.
    pub fn over(
        p: &Polygon,
        input: &FitInput,
        in_cell_order: Option<f64>,
        z: [f64; 2],
        building_z: [f64; 2],
        axes: Axes,
    ) -> Option<Returns> {
        let stacked = shape::Catchment::new(p, building_z);
        // Points in cell order: only the cells under the room.
        let (lo, hi) = stacked.bounds();
        let stretches = match in_cell_order {
            Some(cell) => within_box(&input.points, lo, hi, cell),
            None => std::iter::once(0..input.points.len()).collect(),
        };
        // One pass: the story's returns are counted, and the extent taken
        // over every story's.
        let mut points = 0;
        let mut seen = Told::default();
        for i in stretches.iter().flat_map(|r| r.clone()) {
            let q = input.points[i];
            if !stacked.holds(q) {
                continue;
            }
            points += u64::from((z[0]..=z[1]).contains(&q[2]));
            seen.add(axes.uv([q[0], q[1]]), || {
                let scanner = input.setups.get(input.setup_of[i] as usize);
                let beyond = scanner.and_then(|&f| stacked.faced_from_beyond(q, f));
                beyond.map_or([true; 2], |edge| telling(axes, edge))
            });
        }
        if points == 0 {
            return None;
        }
        Some(Returns {
            points,
            seen: seen.extent()?,
            piece: extent(p.exterior().0.iter().map(|c| axes.uv([c.x, c.y])))?,
        })
    }
}

/// How far the pieces beside piece `i` were seen along each axis: those
/// next to it across the other axis (a wall's thickness apart at most)
/// that share at least half of the shorter's extent along this one, and
/// are no corridors.
pub fn beside<P>(pieces: &[(P, Returns)], i: usize) -> [Option<Range>; 2] {
    let me = &pieces[i].1;
    [0, 1].map(|k| {
        let across = 1 - k;
        let mut reach: Option<Range> = None;
        for (j, (_, other)) in pieces.iter().enumerate() {
            let (a, b) = (me.piece, other.piece);
            let gap = a[across].min.max(b[across].min) - a[across].max.min(b[across].max);
            let shared = a[k].max.min(b[k].max) - a[k].min.max(b[k].min);
            let shorter = (a[k].max - a[k].min).min(b[k].max - b[k].min);
            // A corridor's length says nothing of the rooms along it.
            let corridor = b[across].max - b[across].min < CORRIDOR;
            if j != i && !corridor && (-0.05..=BETWEEN).contains(&gap) && shared >= 0.5 * shorter {
                Range::extend(&mut reach, other.seen[k].min);
                Range::extend(&mut reach, other.seen[k].max);
            }
        }
        reach
    })
}

/// The part of piece `p` that its returns show: along each axis, as far
/// again past their extent as they span (at least [`BEYOND_SEEN`]; the
/// seen part is, at the median, half of what it belongs to: Gott's
/// delta-t argument), and as far as the pieces beside it were seen
/// (`beside`). A corridor runs on to its end. The largest part left.
pub fn shown(
    p: &Polygon,
    r: &Returns,
    axes: Axes,
    beside: [Option<Range>; 2],
    one_room: [bool; 2],
) -> Option<Polygon> {
    let kept = |k: usize| {
        let (s, piece) = (r.seen[k], r.piece[k]);
        let across = r.piece[1 - k].max - r.piece[1 - k].min;
        let on = if across < CORRIDOR || one_room[k] {
            f64::INFINITY
        } else {
            (s.max - s.min).max(BEYOND_SEEN)
        };
        let (lo, hi) = beside[k].map_or((s.min, s.max), |b| (b.min, b.max));
        Range {
            min: (s.min - on).min(lo).max(piece.min - 1.0),
            max: (s.max + on).max(hi).min(piece.max + 1.0),
        }
    };
    let (u, v) = (kept(0), kept(1));
    let cut = polygon(&[
        axes.world([u.min, v.min]),
        axes.world([u.max, v.min]),
        axes.world([u.max, v.max]),
        axes.world([u.min, v.max]),
    ]);
    p.intersection(&cut)
        .0
        .into_iter()
        .max_by(|a, b| a.unsigned_area().total_cmp(&b.unsigned_area()))
}

/// Along which axes a return on a wall's face, seen from beyond the
/// room's edge along `edge` (a unit direction), tells how far the room
/// was seen: across that edge only, where it shows the room reaching
/// the wall. Along it such returns lie anywhere (a corridor wall's far
/// face seen along the corridor, its noise past the wall's thickness).
fn telling(axes: Axes, edge: [f64; 2]) -> [bool; 2] {
    let along_u = (edge[0] * axes.axis[0] + edge[1] * axes.axis[1]).abs() >= FRAC_1_SQRT_2;
    [!along_u, along_u]
}

/// The range of returns along each axis where they tell it ([`telling`];
/// or, where none does, of them all).
#[derive(Default)]
struct Told {
    told: [Option<Range>; 2],
    all: [Option<Range>; 2],
}

impl Told {
    /// A return at `q`, along which axes it tells (asked only where it
    /// would widen what is told: most returns lie within).
    fn add(&mut self, q: [f64; 2], tells: impl FnOnce() -> [bool; 2]) {
        let wider = |r: Option<Range>, x: f64| r.is_none_or(|r| x < r.min || x > r.max);
        let widens = [0, 1].map(|k| wider(self.told[k], q[k]));
        let tells = if widens.iter().any(|&w| w) {
            tells()
        } else {
            [false; 2]
        };
        for k in 0..2 {
            Range::extend(&mut self.all[k], q[k]);
            if widens[k] && tells[k] {
                Range::extend(&mut self.told[k], q[k]);
            }
        }
    }

    fn extent(&self) -> Option<[Range; 2]> {
        Some([self.told[0].or(self.all[0])?, self.told[1].or(self.all[1])?])
    }
}

/// The range of `points` along each axis; None without any.
fn extent(points: impl Iterator<Item = [f64; 2]>) -> Option<[Range; 2]> {
    let mut r: [Option<Range>; 2] = [None, None];
    for q in points {
        Range::extend(&mut r[0], q[0]);
        Range::extend(&mut r[1], q[1]);
    }
    Some([r[0]?, r[1]?])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn range(r: [f64; 2]) -> Range {
        Range {
            min: r[0],
            max: r[1],
        }
    }

    /// A piece over `u` by `v` whose returns were seen over `seen`.
    fn piece(u: [f64; 2], v: [f64; 2], seen: [[f64; 2]; 2]) -> (Polygon, Returns) {
        let p = polygon(&[[u[0], v[0]], [u[1], v[0]], [u[1], v[1]], [u[0], v[1]]]);
        let r = Returns {
            points: 1000,
            seen: seen.map(range),
            piece: [range(u), range(v)],
        };
        (p, r)
    }

    #[test]
    fn a_room_seen_near_its_window_runs_as_deep_as_the_rooms_beside_it() {
        // Three rooms 4 m wide and 8 m deep along a facade at v = 0, with
        // 12 cm partitions; the middle one seen only 1.5 m in.
        let pieces = [
            piece([0.0, 4.0], [0.0, 8.0], [[0.0, 4.0], [0.0, 7.9]]),
            piece([4.12, 8.12], [0.0, 8.0], [[4.12, 8.12], [0.0, 1.5]]),
            piece([8.24, 12.24], [0.0, 8.0], [[8.24, 12.24], [0.0, 7.8]]),
        ];
        let (p, r) = &pieces[1];
        let axes = Axes { axis: [1.0, 0.0] };
        let alone = shown(p, r, axes, [None, None], [false; 2]).unwrap();
        assert!((alone.unsigned_area() - 4.0 * 3.0).abs() < 1e-6);
        let with = shown(p, r, axes, beside(&pieces, 1), [false; 2]).unwrap();
        assert!((with.unsigned_area() - 4.0 * 7.9).abs() < 1e-6);
    }

    #[test]
    fn returns_from_beyond_an_edge_tell_how_far_the_room_was_seen_only_across_it() {
        let axes = Axes { axis: [1.0, 0.0] };
        // On the room's near wall (a reveal): across it, x tells.
        assert_eq!(telling(axes, [0.0, 1.0]), [true, false]);
        // Along a corridor wall's far face: x does not.
        assert_eq!(telling(axes, [-1.0, 0.0]), [false, true]);
        let mut told = Told::default();
        told.add([1.5, 0.3], || [true; 2]);
        told.add([5.0, 2.0], || [true; 2]);
        told.add([17.5, 4.9], || [false, true]);
        let e = told.extent().unwrap();
        assert_eq!((e[0].min, e[0].max, e[1].max), (1.5, 5.0, 4.9));
    }

    #[test]
    fn a_corridor_beside_rooms_does_not_lengthen_them() {
        // A 1.8 m corridor along u seen over its 20 m, and a room beside
        // it seen over 2 m of its 10 m.
        let pieces = [
            piece([0.0, 20.0], [0.0, 1.8], [[0.0, 20.0], [0.0, 1.8]]),
            piece([0.0, 10.0], [1.92, 6.0], [[0.0, 2.0], [1.92, 6.0]]),
        ];
        assert!(beside(&pieces, 1)[0].is_none());
    }
}
