//! Partitions no beam saw. From a tripod in front of a facade, the beams
//! into each room fan away from the partitions that bound it, so a
//! partition is often seen from neither side, and two rooms come out as
//! one piece. Two cues close them again:
//!
//! - regularity: rooms along a facade are of a kind, so a piece as wide
//!   as several of the building's rooms is that many rooms (rooms along
//!   a facade are a few metres wide, so a story seen as one piece is
//!   cut too);
//! - free space: a partition stands only on a line that no beam crossed
//!   (but at its ends or through a door's width).
//!
//! A cut needs returns on both sides, or one side seen as densely as the
//! story's rooms: beams that filled a room and stopped at a line no beam
//! crossed stopped at its partition, and the room beyond it, whose
//! windows let nothing in, is not seen (and gets no polygon).
//!
//! A piece is cut in the unseen stretch nearest to each of its regular
//! divisions, where the story's returns show a partition (above); the side made
//! there runs along no wall that was seen (`wall: null`, inferred). In
//! the stretch, a partition meets the walls at its ends at a pier, never
//! across a window or a door: it is taken at the middle of the pier
//! nearest the division, or at the stretch's middle where no wall's
//! openings tell the piers.

use geo::{Area, BooleanOps, Coord, LineString, MultiLineString, Polygon};
use rayon::prelude::*;

use super::MIN_RETURNS;
use super::bands;
use super::free_space::Beams;
use super::reflex;
use super::seen::CORRIDOR;
use super::shape::{Axes, polygon};

/// Lines across a piece are tried this far apart, metres.
const STEP: f64 = 0.1;
/// Each side of a cut is at least this wide, metres: the narrowest rooms
/// (a single office, 2.4 m; a bathroom less).
const MIN_SIDE: f64 = 2.0;
/// A piece is a row of rooms if it fills this much of its box along the
/// building's axes.
const RECTANGLE: f64 = 0.9;

/// The narrowest stretch an unseen partition stands in, metres. No beam
/// crossed the lines from the window of the room on one side to the
/// window of the room on the other (a beam towards the partition would
/// have seen it), so the stretch spans the pier between them: the
/// partition's width and each reveal's clearance from it (a frame and
/// its plaster, 40 cm or more), with a jamb's play each side.
const MIN_SHADOW: f64 = 2.0 * 0.4 + 0.12 + 2.0 * JAMB;

/// The building's typical room is at most this wide along its longest
/// wall (the facade, from the street), metres. Cellular offices and the
/// rooms of homes are 3 to 6 m wide along a facade; pieces that tell a
/// wider typical width are rows merged where no partition was seen (most
/// of a story's, or a story seen as one piece). An open-plan floor shows
/// no partition either: its cuts are inferred, and say so.
const WIDEST_TYPICAL: f64 = 8.0;

/// A side of a cut is seen densely, as a room beams filled through a
/// clear window, with at least this share of the returns per square
/// metre of the story's median piece. A side seen more sparsely (through
/// blinds, or at a grazing angle across a large room) may be part of a
/// room that runs on unseen.
const WELL_SEEN: f64 = 0.5;

/// Pieces that tell the building's room width, at least.
const MIN_TOLD: usize = 3;
/// A piece this many typical widths wide may be two rooms (2.75 three,
/// and so on): rooms vary, and the typical width is their lower median,
/// so two side by side are often less than twice it.
const TWO_ROOMS: f64 = 1.75;

/// The part of the plane (within `e`, grown) on one side of the line
/// at `at` across `axis`: below it, or above.
fn half(axes: Axes, e: [[f64; 2]; 2], axis: usize, at: f64, below: bool) -> Polygon {
    let mut r = e.map(|[lo, hi]| [lo - 1.0, hi + 1.0]);
    if below {
        r[axis][1] = at;
    } else {
        r[axis][0] = at;
    }
    let corner = |i: usize, j: usize| {
        let mut uv = [0.0; 2];
        uv[axis] = r[axis][i];
        uv[1 - axis] = r[1 - axis][j];
        axes.world(uv)
    };
    polygon(&[corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1)])
}

/// The line at `at` across `axis`, over `e` and past it.
fn line(axes: Axes, e: [[f64; 2]; 2], axis: usize, at: f64) -> MultiLineString {
    let end = |k: usize| {
        let mut uv = [at; 2];
        uv[1 - axis] = e[1 - axis][k] + if k == 0 { -1.0 } else { 1.0 };
        let q = axes.world(uv);
        Coord { x: q[0], y: q[1] }
    };
    MultiLineString::new(vec![LineString::new(vec![end(0), end(1)])])
}

/// How wide the building's rooms are along each axis.
#[derive(Debug, Clone)]
pub struct Widths {
    pub axes: Axes,
    /// The median width of the pieces that are no corridors, if any.
    typical: [Option<f64>; 2],
    /// Whether enough pieces tell it ([`told`]).
    told: [bool; 2],
}

impl Widths {
    /// Of every story's pieces.
    pub fn of<'p>(pieces: impl Iterator<Item = &'p Polygon>, axes: Axes) -> Widths {
        let mut widths = [Vec::new(), Vec::new()];
        let mut extents = Vec::new();
        for p in pieces {
            let e = axes.extent(p);
            let w = e.map(|[lo, hi]| hi - lo);
            if w[0] >= CORRIDOR && w[1] >= CORRIDOR {
                widths[0].push(w[0]);
                widths[1].push(w[1]);
                extents.push(e);
            }
        }
        let told = [0, 1].map(|k| told(&extents, k));
        // The lower median: a row merged into one piece is wider than any
        // room, and must not set the width.
        let mut typical = widths.map(lower_median);
        typical[0] = typical[0].map(|t| t.min(WIDEST_TYPICAL));
        tracing::debug!("typical room widths {typical:?}");
        Widths {
            axes,
            typical,
            told,
        }
    }

    /// Along which axes piece `p` is one room: narrower than two of the
    /// building's rooms ([`TWO_ROOMS`]), so that no unseen partition is
    /// to be expected in it (none is cut there), where the pieces tell a
    /// room's width along that axis ([`told`]).
    pub fn one_room(&self, p: &Polygon) -> [bool; 2] {
        let e = self.axes.extent(p);
        [0, 1].map(|k| {
            self.told[k] && self.typical[k].is_some_and(|t| e[k][1] - e[k][0] < TWO_ROOMS * t)
        })
    }
}

/// The lower median of `values` (the smaller middle one of an even
/// count), if any.
fn lower_median(mut values: Vec<f64>) -> Option<f64> {
    values.sort_by(f64::total_cmp);
    values.get(values.len().saturating_sub(1) / 2).copied()
}

/// Whether pieces of these `extents` tell a room's width along `axis`:
/// [`MIN_TOLD`] of them, or two beside each other along it (sharing
/// less than half the narrower's extent there). Two side by side across
/// it have the one length of a row, which may be of several rooms.
fn told(extents: &[[[f64; 2]; 2]], axis: usize) -> bool {
    let beside = |a: &[[f64; 2]; 2], b: &[[f64; 2]; 2]| {
        let (a, b) = (a[axis], b[axis]);
        let shared = a[1].min(b[1]) - a[0].max(b[0]);
        shared < 0.5 * (a[1] - a[0]).min(b[1] - b[0])
    };
    extents.len() >= MIN_TOLD || matches!(extents, [a, b] if beside(a, b))
}

/// How densely a story's pieces were seen.
pub struct Seen<F> {
    /// The story's returns over a polygon.
    pub returns: F,
    /// Returns per square metre of a side seen densely ([`WELL_SEEN`]).
    dense: f64,
}

impl<F: Fn(&Polygon) -> u64 + Sync> Seen<F> {
    /// Of the story's `pieces`, by their `returns`.
    pub fn of(pieces: &[Polygon], returns: F) -> Seen<F> {
        let densities: Vec<f64> = pieces
            .par_iter()
            .map(|p| (returns(p), p.unsigned_area()))
            .filter(|&(n, _)| n >= MIN_RETURNS)
            .map(|(n, area)| n as f64 / area)
            .collect();
        let median = lower_median(densities);
        Seen {
            returns,
            dense: WELL_SEEN * median.unwrap_or(f64::INFINITY),
        }
    }

    /// Whether a cut into `a` and `b` (their largest parts) has a
    /// partition to show for it: both sides seen, or one seen densely
    /// where the cut bounds the fan of beams that filled it (`fan`, see
    /// [`bound_a_fan`]).
    fn shows_a_partition(
        &self,
        a: Option<&Polygon>,
        b: Option<&Polygon>,
        fan: impl FnOnce() -> bool,
    ) -> bool {
        let count = |p: Option<&Polygon>| p.map(|p| ((self.returns)(p), p.unsigned_area()));
        let seen = |c: Option<(u64, f64)>| c.is_some_and(|(n, _)| n >= MIN_RETURNS);
        let dense = |c: Option<(u64, f64)>| {
            seen(c) && c.is_some_and(|(n, area)| n as f64 >= self.dense * area)
        };
        let (a, b) = (count(a), count(b));
        (seen(a) && seen(b)) || ((dense(a) || dense(b)) && fan())
    }
}

/// Piece `p`, cut where unseen partitions stand: along an axis it is at
/// least [`TWO_ROOMS`] of the building's typical widths on, it holds as
/// many rooms as that width goes into it (counted up from a quarter
/// short); it is cut at the middle of the unseen stretch nearest to one
/// of their regular divisions (within half a width), where the sides
/// show a partition there ([`Seen::shows_a_partition`]), and each side
/// is cut again.
/// A piece that is not a rectangle is not a row of rooms: it is split at
/// an inner corner where it can be ([`reflex`]), and its parts are cut.
/// A rectangle that no row cut divides may still run round the end of a
/// wall into what the scan did not see (an L-shaped building's notch): it
/// is split there where it can be ([`reflex::round_a_wall_end`]).
pub fn cut(
    p: Polygon,
    beams: &Beams,
    widths: &Widths,
    openings: &Openings,
    seen: &Seen<impl Fn(&Polygon) -> u64 + Sync>,
) -> Vec<Polygon> {
    let axes = widths.axes;
    let e = axes.extent(&p);
    let boxed = (e[0][1] - e[0][0]) * (e[1][1] - e[1][0]);
    let split = |p: Polygon, parts: Option<Vec<Polygon>>| match parts {
        Some(parts) => parts
            .into_iter()
            .flat_map(|part| cut(part, beams, widths, openings, seen))
            .collect(),
        None => vec![p],
    };
    if p.unsigned_area() < RECTANGLE * boxed {
        let parts = reflex::split(&p, beams, axes, &seen.returns);
        return split(p, parts);
    }
    for axis in 0..2 {
        let Some(typical) = widths.typical[axis] else {
            continue;
        };
        let [lo, hi] = e[axis];
        let rooms = ((hi - lo) / typical + (2.0 - TWO_ROOMS)).floor();
        // A corridor is no row of rooms: it runs on to the walls that end it.
        let corridor = e[1 - axis][1] - e[1 - axis][0] < CORRIDOR;
        if rooms < 2.0 || corridor {
            continue;
        }
        let stretches = unseen_stretches(&p, beams, axes, e, axis);
        let piers = openings.piers(axes, e, axis);
        for i in 1..rooms as usize {
            let regular = lo + i as f64 * (hi - lo) / rooms;
            let Some(stretch) = nearest_stretch(&stretches, [lo, hi], regular, typical / 2.0)
            else {
                continue;
            };
            let sides = |at: f64| {
                let side = |below| side(&p, axes, e, axis, at, below);
                (side(true), side(false))
            };
            let shown = |at: f64, (a, b): &(Vec<Polygon>, Vec<Polygon>)| {
                let chords = || chords(&p, axes, e, axis, at);
                seen.shows_a_partition(a.first(), b.first(), || bound_a_fan(beams, &chords()))
            };
            // Whether to cut is the stretch's to tell, where its pier's.
            let middle = 0.5 * (stretch[0] + stretch[1]);
            let at_middle = sides(middle);
            if !shown(middle, &at_middle) {
                continue;
            }
            let pier = in_stretch(stretch, &piers, regular);
            let at_pier = (pier != middle && (lo + MIN_SIDE..=hi - MIN_SIDE).contains(&pier))
                .then(|| sides(pier))
                .filter(|parts| shown(pier, parts));
            let (at, (a, b)) = match at_pier {
                Some(parts) => (pier, parts),
                None => (middle, at_middle),
            };
            tracing::debug!("piece cut at {at:.2} across axis {axis} (regular {regular:.2})");
            return a
                .into_iter()
                .chain(b)
                .flat_map(|part| cut(part, beams, widths, openings, seen))
                .collect();
        }
    }
    // A row of rooms no further: it may still run round a wall's end.
    let parts = reflex::round_a_wall_end(&p, beams, axes, &seen.returns);
    split(p, parts)
}

/// The stretches along `axis` of `p` where the lines across it are
/// unseen, `[from, to]`, at [`STEP`]s. A partition no beam saw stands in
/// one of them, each side's beams stopping short of it, and where in it
/// is not known: it is taken at the middle, and one stretch holds one
/// partition (two rooms' windows leave one shadow between them, however
/// wide).
fn unseen_stretches(
    p: &Polygon,
    beams: &Beams,
    axes: Axes,
    e: [[f64; 2]; 2],
    axis: usize,
) -> Vec<[f64; 2]> {
    let [lo, hi] = e[axis];
    let at = |k: usize| lo + k as f64 * STEP;
    let steps = ((hi - lo) / STEP).floor() as usize;
    let free: Vec<usize> = (1..steps)
        .filter(|&k| unseen(p, beams, axes, e, axis, at(k)))
        .collect();
    free.chunk_by(|a, b| b - a == 1)
        .map(|run| [at(run[0]), at(run[run.len() - 1])])
        .collect()
}

/// The unseen stretch that comes within `reach` of `regular`, nearest
/// first, if it is as wide as a pier between two rooms' windows
/// ([`MIN_SHADOW`]) and its middle leaves [`MIN_SIDE`] to the piece's
/// ends `[lo, hi]` each side.
fn nearest_stretch(
    stretches: &[[f64; 2]],
    [lo, hi]: [f64; 2],
    regular: f64,
    reach: f64,
) -> Option<[f64; 2]> {
    let off = |b: &[f64; 2]| (b[0] - regular).max(regular - b[1]).max(0.0);
    stretches
        .iter()
        .filter(|b| off(b) <= reach && b[1] - b[0] >= MIN_SHADOW)
        .filter(|b| (lo + MIN_SIDE..=hi - MIN_SIDE).contains(&(0.5 * (b[0] + b[1]))))
        .min_by(|a, b| off(a).total_cmp(&off(b)))
        .copied()
}

/// Where in `stretch` a partition stands: at the middle of the pier
/// nearest `regular` (as far into the stretch as the pier reaches), or
/// at the stretch's middle where no pier meets it.
fn in_stretch(stretch: [f64; 2], piers: &[[f64; 2]], regular: f64) -> f64 {
    let [s0, s1] = stretch;
    piers
        .iter()
        .filter(|&&[a, b]| a < s1 && b > s0)
        .map(|&[a, b]| {
            let [from, to] = [a.max(s0), b.min(s1)];
            // The piers past the walls' last openings have no middle.
            if a.is_finite() && b.is_finite() {
                (0.5 * (a + b)).clamp(from, to)
            } else {
                0.5 * (from + to)
            }
        })
        .min_by(|a, b| (a - regular).abs().total_cmp(&(b - regular).abs()))
        .unwrap_or(0.5 * (s0 + s1))
}

/// Half a partition's width and the play of a fitted jamb, metres: a
/// pier narrower than twice this holds no partition.
const JAMB: f64 = 0.1;

/// The openings of a story's walls: each its ends in the plan and its
/// wall's direction (an opening seen through by one scanner column has
/// no width to tell it).
pub struct Openings(pub Vec<([[f64; 2]; 2], [f64; 2])>);

impl Openings {
    /// The openings of `walls` that are on story `z` (they overlap it).
    pub fn of_story(walls: &[crate::fit::PlanWall], z: [f64; 2]) -> Openings {
        let on_story = |o: &&crate::fit::Opening| o.z_max > z[0] && o.z_min < z[1];
        Openings(
            walls
                .iter()
                .filter_map(|w| Some((w, w.along()?.0)))
                .flat_map(|(w, dir)| {
                    w.openings
                        .iter()
                        .filter(on_story)
                        .map(move |o| ([o.start, o.end], dir))
                })
                .collect(),
        )
    }

    /// The piers along `axis` of the walls that bound a piece of extent
    /// `e` across it: the stretches between the openings that run along
    /// `axis` within a metre of a side of `e` (a wall's face or back),
    /// `[from, to]` in order; none where those walls have no openings
    /// (they do not tell).
    fn piers(&self, axes: Axes, e: [[f64; 2]; 2], axis: usize) -> Vec<[f64; 2]> {
        let across = 1 - axis;
        let near_side = |v: f64| {
            let [lo, hi] = e[across];
            (v - lo).abs() < 1.0 || (v - hi).abs() < 1.0
        };
        // Walls within 18° of the axis (their direction a vector in the
        // axes as a point is).
        let mut spans: Vec<[f64; 2]> = self
            .0
            .iter()
            .filter(|(_, dir)| axes.uv(*dir)[axis].abs() > 0.95)
            .map(|(ends, _)| ends.map(|q| axes.uv(q)))
            .filter(|[a, b]| near_side(0.5 * (a[across] + b[across])))
            .map(|[a, b]| [a[axis].min(b[axis]) - JAMB, a[axis].max(b[axis]) + JAMB])
            .collect();
        if spans.is_empty() {
            return Vec::new();
        }
        spans.sort_by(|a, b| a[0].total_cmp(&b[0]));
        let mut piers = Vec::new();
        let mut from = f64::NEG_INFINITY;
        for [a, b] in spans {
            if a > from {
                piers.push([from, a]);
            }
            from = from.max(b);
        }
        piers.push([from, f64::INFINITY]);
        piers
    }
}

/// The parts of `p` on one side of the line at `at` across `axis`
/// (below it, or above), largest first: an L-shaped piece may leave two.
pub(super) fn side(
    p: &Polygon,
    axes: Axes,
    e: [[f64; 2]; 2],
    axis: usize,
    at: f64,
    below: bool,
) -> Vec<Polygon> {
    let mut parts = p.intersection(&half(axes, e, axis, at, below)).0;
    parts.sort_by(|a, b| b.unsigned_area().total_cmp(&a.unsigned_area()));
    parts
}

/// Where the line at `at` across `axis` (over `e`, `p`'s extent) runs
/// inside `p`.
pub(super) fn chords(
    p: &Polygon,
    axes: Axes,
    e: [[f64; 2]; 2],
    axis: usize,
    at: f64,
) -> MultiLineString {
    p.clip(&line(axes, e, axis, at), false)
}

/// Whether no beam crossed `chords` (but at their ends or through a
/// door's width), and no scanner stood on them.
pub(super) fn none_crossed(beams: &Beams, chords: &MultiLineString) -> bool {
    every_chord(chords, |a, z| {
        !beams.stood_near(a, z) && bands::allowed(beams, a, z)
    })
}

/// Whether `test` holds of every chord's ends.
fn every_chord(chords: &MultiLineString, test: impl Fn([f64; 2], [f64; 2]) -> bool) -> bool {
    chords
        .0
        .iter()
        .all(|inside| match (inside.0.first(), inside.0.last()) {
            (Some(a), Some(z)) => test([a.x, a.y], [z.x, z.y]),
            _ => true,
        })
}

/// Whether `chords` bound a fan of beams beside them: a scanner looked
/// along them, no beam crossed them at all (but at their ends), and no
/// scanner stood on them.
fn bound_a_fan(beams: &Beams, chords: &MultiLineString) -> bool {
    every_chord(chords, |a, z| {
        beams.looked_along(a, z) && !beams.stood_near(a, z) && bands::uncrossed(beams, a, z)
    })
}

/// How long `chords` are, metres.
pub(super) fn length(chords: &MultiLineString) -> f64 {
    chords
        .0
        .iter()
        .flat_map(|inside| inside.0.windows(2))
        .map(|s| (s[1].x - s[0].x).hypot(s[1].y - s[0].y))
        .sum()
}

/// Whether no beam crossed the line at `at` across `axis` where it runs
/// inside `p`.
fn unseen(p: &Polygon, beams: &Beams, axes: Axes, e: [[f64; 2]; 2], axis: usize, at: f64) -> bool {
    none_crossed(beams, &chords(p, axes, e, axis, at))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::FitInput;

    /// A 16 x 8 m piece behind a facade at y = 0, seen from a tripod at
    /// (8, -10): through a window each side of x = 8, whose beams fan
    /// away from the middle to the back wall (x 1 to 6.5, and 9.5 to 15),
    /// and, with `across`, through a window in the middle too, whose
    /// beams cross x = 8 all the way back.
    fn scan(across: bool) -> FitInput {
        let mut ends: Vec<f64> = (0..56)
            .map(|i| 1.0 + 0.1 * f64::from(i))
            .chain((0..56).map(|i| 9.5 + 0.1 * f64::from(i)))
            .collect();
        if across {
            ends.extend((0..500).map(|i| 3.0 + 0.02 * f64::from(i)));
        }
        let points: Vec<[f64; 3]> = ends.iter().map(|&x| [x, 8.0, 1.5]).collect();
        // From a tripod at x = 6 for the beams across.
        let setup_of = ends
            .iter()
            .enumerate()
            .map(|(i, _)| u32::from(i >= 112))
            .collect();
        FitInput {
            points,
            setup_of,
            setups: vec![[8.0, -10.0, 1.5], [6.0, -10.0, 1.5]],
        }
    }

    fn rectangle(x: [f64; 2], y: [f64; 2]) -> Polygon {
        polygon(&[[x[0], y[0]], [x[1], y[0]], [x[1], y[1]], [x[0], y[1]]])
    }

    /// The widths of a building whose other pieces are `others` wide
    /// along x (8 m deep).
    fn widths(others: &[f64]) -> Widths {
        let axes = Axes { axis: [1.0, 0.0] };
        let pieces: Vec<Polygon> = others
            .iter()
            .map(|&w| rectangle([0.0, w], [0.0, 8.0]))
            .collect();
        Widths::of(pieces.iter(), axes)
    }

    fn cuts(input: &FitInput, others: &[f64]) -> Vec<Polygon> {
        cuts_with(input, others, Openings(Vec::new()))
    }

    fn cuts_with(input: &FitInput, others: &[f64], openings: Openings) -> Vec<Polygon> {
        cuts_of(16.0, input, others, openings)
    }

    /// The cuts of a piece `width` m wide along x and 8 m deep.
    fn cuts_of(width: f64, input: &FitInput, others: &[f64], openings: Openings) -> Vec<Polygon> {
        let seen = Seen::of(&[], |_: &Polygon| u64::MAX);
        cuts_seen(width, input, others, openings, &seen)
    }

    fn cuts_seen(
        width: f64,
        input: &FitInput,
        others: &[f64],
        openings: Openings,
        seen: &Seen<impl Fn(&Polygon) -> u64 + Sync>,
    ) -> Vec<Polygon> {
        let beams = Beams::of_stories(input, &[[0.0, 3.0]]);
        let piece = rectangle([0.0, width], [0.0, 8.0]);
        cut(piece, &beams[0], &widths(others), &openings, seen)
    }

    /// A story whose returns lie `density` per m² over x < 8 and none
    /// past it, beside two rooms seen at 40 per m².
    fn seen_west_of_8(density: f64) -> Seen<impl Fn(&Polygon) -> u64 + Sync> {
        let returns = move |p: &Polygon| {
            let west = p.intersection(&rectangle([-100.0, 8.0], [-100.0, 100.0]));
            let beside = p.intersection(&rectangle([100.0, 200.0], [-100.0, 100.0]));
            (density * west.unsigned_area() + 40.0 * beside.unsigned_area()) as u64
        };
        let story = [
            rectangle([0.0, 16.0], [0.0, 8.0]),
            rectangle([100.0, 108.0], [0.0, 8.0]),
            rectangle([108.2, 116.0], [0.0, 8.0]),
        ];
        Seen::of(&story, returns)
    }

    #[test]
    fn a_piece_twice_as_wide_as_the_buildings_rooms_is_cut_where_no_beam_crossed() {
        let pieces = cuts(&scan(false), &[7.5, 8.0, 16.0]);
        assert_eq!(pieces.len(), 2, "{pieces:?}");
        // The beams fan away from x = 6.9 to 9.1 (at the facade) and from
        // the back wall's 6.5 to 9.5: the cut is at the regular division.
        let e = Axes { axis: [1.0, 0.0] }.extent(&pieces[0]);
        assert!((e[0][1] - 8.0).abs() < 1e-6, "{e:?}");
        let area: f64 = pieces.iter().map(|p| p.unsigned_area()).sum();
        assert!((area - 128.0).abs() < 1e-6);
    }

    #[test]
    fn a_partition_no_beam_saw_is_taken_at_the_middle_of_the_stretch_no_beam_crossed() {
        // Rooms 5 m wide: the regular divisions are at 5.3 and 10.7, and
        // the one unseen stretch (6.9 to 9.1, the facade's) is 1.6 m from
        // the first: one cut, at its middle, not at its edge.
        let pieces = cuts(&scan(false), &[5.0, 5.0, 6.0]);
        assert_eq!(pieces.len(), 2, "{pieces:?}");
        let e = Axes { axis: [1.0, 0.0] }.extent(&pieces[0]);
        assert!((e[0][1] - 8.0).abs() < 0.06, "{e:?}");
    }

    #[test]
    fn in_its_stretch_a_partition_meets_the_facade_at_the_middle_of_a_pier() {
        // The facade's windows at x 1.5 to 6.7 and 10 to 14.5 leave a pier
        // from 6.7 to 10 (less a jamb's play each side): its middle, 8.35,
        // is in the stretch no beam crossed (6.9 to 9.1), off its middle.
        let along_x = [1.0, 0.0];
        let windows = Openings(vec![
            ([[1.5, 0.0], [6.7, 0.0]], along_x),
            ([[10.0, 0.0], [14.5, 0.0]], along_x),
        ]);
        let pieces = cuts_with(&scan(false), &[5.0, 5.0, 6.0], windows);
        assert_eq!(pieces.len(), 2, "{pieces:?}");
        let e = Axes { axis: [1.0, 0.0] }.extent(&pieces[0]);
        assert!((e[0][1] - 8.35).abs() < 1e-6, "{e:?}");
    }

    #[test]
    fn no_partition_stands_in_a_stretch_narrower_than_a_pier_between_two_rooms_windows() {
        // Such a stretch is the shadow of a pier between two windows of
        // one room.
        let piece = [0.0, 16.0];
        assert_eq!(nearest_stretch(&[[7.6, 8.4]], piece, 8.0, 4.0), None);
        let wider = [[7.6, 8.4], [6.9, 9.1]];
        assert_eq!(nearest_stretch(&wider, piece, 8.0, 4.0), Some([6.9, 9.1]));
    }

    #[test]
    fn a_room_seen_densely_ends_where_no_beam_crossed_and_the_room_beyond_was_not_seen() {
        // The beams filled the west room (40 returns per m², as the rooms
        // beside) and stopped short of x = 8; the east room's windows let
        // nothing in.
        let pieces = |density: f64| {
            let seen = seen_west_of_8(density);
            cuts_seen(
                16.0,
                &scan(false),
                &[7.5, 8.0, 16.0],
                Openings(Vec::new()),
                &seen,
            )
        };
        assert_eq!(pieces(40.0).len(), 2);
        // Seen at 10 per m², through blinds: the room may run on unseen.
        assert_eq!(pieces(10.0).len(), 1);
    }

    #[test]
    fn a_piece_whose_middle_beams_crossed_stays_whole() {
        assert_eq!(cuts(&scan(true), &[7.5, 8.0, 16.0]).len(), 1);
    }

    #[test]
    fn a_piece_too_narrow_for_two_of_the_buildings_rooms_stays_whole() {
        // 13 m against rooms of 7.5: 1.73 of them.
        let pieces = cuts_of(13.0, &scan(false), &[7.0, 7.5, 13.0], Openings(Vec::new()));
        assert_eq!(pieces.len(), 1);
    }

    #[test]
    fn two_rooms_side_by_side_may_be_less_than_twice_the_typical_width() {
        // 13 m against rooms of 7.2: 1.81 of them, two rooms.
        let pieces = cuts_of(13.0, &scan(false), &[7.0, 7.2, 13.0], Openings(Vec::new()));
        assert_eq!(pieces.len(), 2);
    }

    #[test]
    fn a_piece_narrower_than_two_of_the_buildings_rooms_is_one_room_along_that_axis() {
        let w = widths(&[5.0, 5.0, 6.0]);
        let piece = |width: f64| rectangle([0.0, width], [0.0, 8.0]);
        assert_eq!(w.one_room(&piece(8.0)), [true, true]);
        assert_eq!(w.one_room(&piece(12.0)), [false, true]);
        // Two pieces may both be rows of rooms: side by side across an
        // axis (one length, a row's) they tell no width along it.
        assert_eq!(widths(&[5.0, 6.0]).one_room(&piece(8.0)), [false, false]);
        // Beside each other along x, they tell the width along x.
        let axes = Axes { axis: [1.0, 0.0] };
        let pair = [
            rectangle([0.0, 5.0], [0.0, 8.0]),
            rectangle([5.2, 11.2], [0.0, 8.0]),
        ];
        let w = Widths::of(pair.iter(), axes);
        assert_eq!(w.one_room(&piece(8.0)), [true, false]);
    }

    #[test]
    fn a_story_seen_as_one_piece_holds_rooms_of_at_most_the_widest_typical_width() {
        // Along the longest wall; across it, rooms run as deep as the
        // building.
        let one = widths(&[19.4]);
        assert_eq!(one.typical, [Some(WIDEST_TYPICAL), Some(8.0)]);
        // 16 m of 8: cut where no beam crossed (6.9 to 9.1).
        assert_eq!(cuts(&scan(false), &[16.0]).len(), 2);
    }

    #[test]
    fn the_typical_width_is_the_lower_median_of_the_pieces_that_are_no_corridors() {
        let w = widths(&[16.0, 4.0, 1.8, 5.0, 12.0]);
        assert_eq!(w.typical[0], Some(5.0));
    }
}
