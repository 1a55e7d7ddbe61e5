//! Pieces that are no rectangles, split at their inner corners. A room
//! whose back wall no beam saw runs on into the corridor behind it, and
//! the rooms of an L-shaped building's wing into the unseen ground beside
//! the other wing: one piece with an inner (reflex) corner where a wall
//! seen stops. Walls run on straight and rooms are rectangles, most of
//! them, so the piece is split on the line of a side of that corner,
//! where no beam crossed it, when what lies on one side has no returns
//! to show that it belongs to the room on the other: the scan did not
//! see it. A hall seen all over, however irregular, stays whole.

use geo::{Area, Polygon};

use super::free_space::Beams;
use super::partitions::{chords, length, none_crossed, side};
use super::shape::{Axes, ring};
use super::{MIN_AREA, MIN_RETURNS};

/// Each part is at least this wide across the split, metres: the
/// narrowest corridors (1.2 m in building codes).
const MIN_PART: f64 = 1.2;
/// A corner turns by at least this much (sine) to be a corner.
const MIN_SINE: f64 = 0.5;

/// The parts of piece `p` split on the line of a side of one of its inner
/// corners that no beam crossed, where `returns` show one part and not
/// another (the shortest such split), if any.
pub fn split(
    p: &Polygon,
    beams: &Beams,
    axes: Axes,
    returns: &impl Fn(&Polygon) -> u64,
) -> Option<Vec<Polygon>> {
    let seen = |x: &Polygon| returns(x) >= MIN_RETURNS;
    let e = axes.extent(p);
    inner_corners(p)
        .flat_map(|q| {
            let q = axes.uv(q);
            [0, 1].map(|axis| (axis, q[axis]))
        })
        .filter_map(|(axis, at)| {
            let parts: Vec<Polygon> = [true, false]
                .into_iter()
                .flat_map(|below| side(p, axes, e, axis, at, below))
                .filter(|part| part.unsigned_area() >= MIN_AREA)
                .collect();
            let wide = |part: &Polygon| {
                let x = axes.extent(part)[axis];
                x[1] - x[0] >= MIN_PART
            };
            if parts.len() < 2 || !parts.iter().all(wide) {
                return None;
            }
            let shown: Vec<bool> = parts.iter().map(seen).collect();
            if !(shown.contains(&true) && shown.contains(&false)) {
                return None;
            }
            let chords = chords(p, axes, e, axis, at);
            none_crossed(beams, &chords).then(|| (length(&chords), parts))
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(length, parts)| {
            tracing::debug!("piece split at an inner corner, {length:.2} m across");
            parts
        })
}

/// The corners of `p`'s outer ring that turn inward.
fn inner_corners(p: &Polygon) -> impl Iterator<Item = [f64; 2]> {
    let ring = ring(p);
    let n = ring.len();
    (0..n).filter_map(move |i| {
        let (a, v, b) = (ring[(i + n - 1) % n], ring[i], ring[(i + 1) % n]);
        let (d, f) = ([v[0] - a[0], v[1] - a[1]], [b[0] - v[0], b[1] - v[1]]);
        // Counter-clockwise: an inner corner turns right.
        let cross = d[0] * f[1] - d[1] * f[0];
        (cross < -MIN_SINE * d[0].hypot(d[1]) * f[0].hypot(f[1])).then_some(v)
    })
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

    fn split_with(input: &FitInput, seen_at: &[[f64; 2]]) -> Option<Vec<Polygon>> {
        let beams = Beams::of_stories(input, &[[0.0, 3.0]]);
        let returns = |p: &Polygon| {
            let seen = seen_at
                .iter()
                .any(|q| p.contains(&geo::Coord { x: q[0], y: q[1] }));
            if seen { 1000 } else { 0 }
        };
        split(
            &room_and_lobe(),
            &beams[0],
            Axes { axis: [1.0, 0.0] },
            &returns,
        )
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
}
