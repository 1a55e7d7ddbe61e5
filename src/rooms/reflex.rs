//! Pieces that are no rectangles, split at their inner corners. A room
//! whose back wall no beam saw runs on into the corridor behind it, and
//! the rooms of an L-shaped building's wing into the unseen ground beside
//! the other wing: one piece with an inner (reflex) corner where a wall
//! seen stops. Walls run on straight and rooms are rectangles, most of
//! them, so the piece is split on the line of a side of that corner,
//! where no beam crossed it, when what lies on one side has no returns
//! to show that it belongs to the room on the other: the scan did not
//! see it. A hall seen all over, however irregular, stays whole.
//!
//! A rectangle may run round the end of a wall inside it (a room whose
//! back wall is the facade of an L's notch, seen short of its corner):
//! it is split on the line of that end, from the wall on, the same way.

use geo::{Area, Contains, LineString, MultiLineString, Polygon};

use super::free_space::Beams;
use super::partitions::{chords, length, none_crossed, side};
use super::shape::{Axes, crossing, polygon, ring};
use super::{MIN_AREA, MIN_RETURNS};

/// Each part is at least this wide across the split, metres: the
/// narrowest corridors (1.2 m in building codes).
const MIN_PART: f64 = 1.2;
/// A corner turns by at least this much (sine) to be a corner.
const MIN_SINE: f64 = 0.5;
/// A side runs on along the building's axis nearest it within this
/// (tangent; 11 degrees): walls stand square, most of them.
const OFF_AXIS: f64 = 0.2;

/// The parts of piece `p` split on the line of a side of one of its inner
/// corners, right across it, that no beam crossed, where `returns` show
/// one part and not another (the shortest such split), if any.
pub fn split(
    p: &Polygon,
    beams: &Beams,
    axes: Axes,
    returns: &impl Fn(&Polygon) -> u64,
) -> Option<Vec<Polygon>> {
    let e = axes.extent(p);
    let ring = ring(p);
    let splits = inner_corners(&ring).flat_map(|i| {
        let q = axes.uv(ring[i]);
        [0, 1].map(|axis| {
            let parts = [true, false]
                .into_iter()
                .flat_map(|below| side(p, axes, e, axis, q[axis], below))
                .collect();
            (parts, chords(p, axes, e, axis, q[axis]), axis)
        })
    });
    shortest(splits, beams, axes, returns)
}

/// The two parts of piece `p`, a rectangle that runs round the end of a
/// wall (a side between two inner corners), split on the line of that
/// end from the wall on to where the line leaves the piece, that no beam
/// crossed, where `returns` show one part and not the other (the
/// shortest such split), if any: what lies behind a wall the room sees,
/// past its end, the scan did not see, and it is not known to be this
/// room.
pub fn round_a_wall_end(
    p: &Polygon,
    beams: &Beams,
    axes: Axes,
    returns: &impl Fn(&Polygon) -> u64,
) -> Option<Vec<Polygon>> {
    let ring = ring(p);
    let n = ring.len();
    let inner: Vec<usize> = inner_corners(&ring).collect();
    // A wall's end: a side between two inner corners, run on either way.
    let ends = inner.iter().filter(|&&i| inner.contains(&((i + 1) % n)));
    let splits = ends
        .flat_map(|&i| {
            let (a, b) = (ring[i], ring[(i + 1) % n]);
            let d = [b[0] - a[0], b[1] - a[1]];
            [((i + 1) % n, d), (i, [-d[0], -d[1]])]
        })
        .filter_map(|(i, along)| {
            let (axis, d, off_axis) = axes.snapped(along);
            if off_axis > OFF_AXIS {
                return None;
            }
            let (parts, chord) = on_ray(p, &ring, i, d)?;
            Some((parts.into(), chord, 1 - axis))
        });
    shortest(splits, beams, axes, returns)
}

/// Of `splits` (the parts, the chords they are split on, and the axis
/// across those), the one on the shortest chords whose parts are each
/// rooms' size and [`MIN_PART`] across, that `returns` show some of and
/// not others, and no beam crossed.
fn shortest(
    splits: impl Iterator<Item = (Vec<Polygon>, MultiLineString, usize)>,
    beams: &Beams,
    axes: Axes,
    returns: &impl Fn(&Polygon) -> u64,
) -> Option<Vec<Polygon>> {
    let seen = |x: &Polygon| returns(x) >= MIN_RETURNS;
    splits
        .filter_map(|(parts, chords, across)| {
            let parts: Vec<Polygon> = parts
                .into_iter()
                .filter(|part| part.unsigned_area() >= MIN_AREA)
                .collect();
            let wide = |part: &Polygon| {
                let x = axes.extent(part)[across];
                x[1] - x[0] >= MIN_PART
            };
            if parts.len() < 2 || !parts.iter().all(wide) {
                return None;
            }
            let shown: Vec<bool> = parts.iter().map(seen).collect();
            if !(shown.contains(&true) && shown.contains(&false)) {
                return None;
            }
            none_crossed(beams, &chords).then(|| (length(&chords), parts))
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(length, parts)| {
            tracing::debug!("piece split at an inner corner, {length:.2} m across");
            parts
        })
}

/// The corners of the counter-clockwise `ring` that turn inward.
fn inner_corners(ring: &[[f64; 2]]) -> impl Iterator<Item = usize> + '_ {
    let n = ring.len();
    (0..n).filter(move |&i| {
        let (a, v, b) = (ring[(i + n - 1) % n], ring[i], ring[(i + 1) % n]);
        let (d, f) = ([v[0] - a[0], v[1] - a[1]], [b[0] - v[0], b[1] - v[1]]);
        // Counter-clockwise: an inner corner turns right.
        let cross = d[0] * f[1] - d[1] * f[0];
        cross < -MIN_SINE * d[0].hypot(d[1]) * f[0].hypot(f[1])
    })
}

/// `p` cut in two along the ray from its corner `ring[i]` along `d`
/// (inward), to where the ray first meets the outer ring, and that cut;
/// None where it meets a hole first, or nothing.
fn on_ray(
    p: &Polygon,
    ring: &[[f64; 2]],
    i: usize,
    d: [f64; 2],
) -> Option<([Polygon; 2], MultiLineString)> {
    let n = ring.len();
    let o = ring[i];
    let outer = (0..n)
        .filter(|&j| j != i && (j + 1) % n != i)
        .filter_map(|j| Some((hit(o, d, ring[j], ring[(j + 1) % n])?, Some(j))));
    let holes = p
        .interiors()
        .iter()
        .flat_map(|h| h.lines())
        .filter_map(|l| Some((hit(o, d, [l.start.x, l.start.y], [l.end.x, l.end.y])?, None)));
    let (t, j) = outer.chain(holes).min_by(|a, b| a.0.total_cmp(&b.0))?;
    let j = j?;
    let at = [o[0] + t * d[0], o[1] + t * d[1]];
    // Counter-clockwise both: from the corner round to the hit, and on.
    let walk = |from: usize, to: usize| {
        (0..n)
            .map(move |k| ring[(from + k) % n])
            .take((to + n - from) % n + 1)
    };
    let first: Vec<[f64; 2]> = walk(i, j).chain([at]).collect();
    let second: Vec<[f64; 2]> = std::iter::once(at).chain(walk((j + 1) % n, i)).collect();
    let mut parts = [polygon(&first), polygon(&second)];
    for h in p.interiors() {
        let Some(c) = h.0.first() else { continue };
        let k = usize::from(!parts[0].contains(c));
        parts[k].interiors_push(h.clone());
    }
    let chord = LineString::from(vec![(o[0], o[1]), (at[0], at[1])]);
    Some((parts, MultiLineString(vec![chord])))
}

/// How far along the ray `o + t d` (t > 0) it meets the segment `[a, b]`.
fn hit(o: [f64; 2], d: [f64; 2], a: [f64; 2], b: [f64; 2]) -> Option<f64> {
    let (t, s) = crossing(o, d, a, b)?;
    (t > 1e-6 && (-1e-9..=1.0 + 1e-9).contains(&s)).then_some(t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::FitInput;
    use crate::rooms::shape::polygon;
    use geo::Contains;

    /// A room 5 m wide and 7 deep, with a lobe 10 m long and 3 deep off
    /// its back: the corridor behind a row of rooms, run together with
    /// the one room whose back wall no beam saw.
    fn room_and_lobe() -> Polygon {
        polygon(&[
            [0.0, 0.0],
            [5.0, 0.0],
            [5.0, 4.0],
            [15.0, 4.0],
            [15.0, 7.0],
            [0.0, 7.0],
        ])
    }

    /// Beams from a tripod west of the piece to `ends`, at mid-height.
    fn beams_to(ends: &[[f64; 2]]) -> FitInput {
        FitInput {
            points: ends.iter().map(|e| [e[0], e[1], 1.5]).collect(),
            setup_of: vec![0; ends.len()],
            setups: vec![[-5.0, 5.5, 1.5]],
        }
    }

    /// A piece's returns: many where it holds one of `seen_at`, else none.
    fn seen_at(seen_at: &[[f64; 2]]) -> impl Fn(&Polygon) -> u64 + '_ {
        |p: &Polygon| {
            let seen = seen_at
                .iter()
                .any(|q| p.contains(&geo::Coord { x: q[0], y: q[1] }));
            if seen { 1000 } else { 0 }
        }
    }

    fn split_with(input: &FitInput, seen: &[[f64; 2]]) -> Option<Vec<Polygon>> {
        let beams = Beams::of_stories(input, &[[0.0, 3.0]]);
        split(&room_and_lobe(), &beams[0], AXES, &seen_at(seen))
    }

    const AXES: Axes = Axes { axis: [1.0, 0.0] };

    fn wall_end_split(p: &Polygon, seen: &[[f64; 2]]) -> Option<Vec<Polygon>> {
        let input = beams_to(&[]);
        let beams = Beams::of_stories(&input, &[[0.0, 3.0]]);
        round_a_wall_end(p, &beams[0], AXES, &seen_at(seen))
    }

    fn areas(parts: &[Polygon]) -> Vec<f64> {
        let mut a: Vec<f64> = parts.iter().map(|p| p.unsigned_area()).collect();
        a.sort_by(f64::total_cmp);
        a
    }

    #[test]
    fn a_lobe_no_return_showed_is_split_off_on_the_shorter_line_of_an_inner_corner() {
        let parts = split_with(&beams_to(&[]), &[[2.5, 2.0]]).expect("split");
        // On x = 5, 3 m across, not on y = 4 (5 m): the room and the lobe.
        assert_eq!(areas(&parts), vec![30.0, 35.0]);
    }

    #[test]
    fn no_line_is_split_on_that_beams_crossed() {
        // Beams across x = 5 between y = 4.2 and 6.8, over more than a door.
        let ends: Vec<[f64; 2]> = (0..27).map(|i| [12.0, 4.2 + 0.1 * f64::from(i)]).collect();
        let parts = split_with(&beams_to(&ends), &[[2.5, 2.0]]).expect("split");
        assert_eq!(areas(&parts), vec![20.0, 45.0]);
    }

    #[test]
    fn a_piece_seen_on_both_sides_of_its_inner_corner_stays_whole() {
        assert!(split_with(&beams_to(&[]), &[[2.5, 2.0], [12.0, 5.5]]).is_none());
    }

    #[test]
    fn a_piece_no_return_showed_stays_whole() {
        assert!(split_with(&beams_to(&[]), &[]).is_none());
    }

    #[test]
    fn what_lies_behind_a_walls_end_that_no_return_showed_is_split_off() {
        // A room 10 m wide and 8 deep behind a facade at y = 0, run round
        // the end of a wall 15 cm thick that comes 4 m in from its east
        // side at y = 5: behind that wall, an L-shaped building's notch.
        let room = polygon(&[
            [0.0, 0.0],
            [10.0, 0.0],
            [10.0, 5.0],
            [6.0, 5.0],
            [6.0, 5.15],
            [10.0, 5.15],
            [10.0, 8.0],
            [0.0, 8.0],
        ]);
        let parts = wall_end_split(&room, &[[3.0, 2.0], [8.0, 2.0]]).expect("split");
        // On x = 6 from the wall's end back, not on through the room.
        let areas: Vec<f64> = areas(&parts)
            .iter()
            .map(|a| (a * 100.0).round() / 100.0)
            .collect();
        assert_eq!(areas, vec![11.4, 68.0]);
    }

    #[test]
    fn a_corridor_is_not_split_at_a_partitions_end_that_stands_into_it() {
        // A corridor 30 m long and 1.85 m wide, a partition's end 10 cm
        // into it at x = 15, seen at its west end only.
        let corridor = polygon(&[
            [0.0, 0.0],
            [15.0, 0.0],
            [15.0, 0.1],
            [15.12, 0.1],
            [15.12, 0.0],
            [30.0, 0.0],
            [30.0, 1.85],
            [0.0, 1.85],
        ]);
        assert!(wall_end_split(&corridor, &[[5.0, 1.0]]).is_none());
    }
}
