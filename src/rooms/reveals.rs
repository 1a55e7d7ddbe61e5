//! How thick a wall is, measured from its openings' reveals. The beams
//! through a window or door hit its jambs, and its sill and head, which
//! run from the face the scan saw back to the wall's other face: the
//! depth at which those returns stop is the wall's thickness, where the
//! other face itself was never seen (an exterior wall scanned from the
//! street).

use super::bands::Band;
use crate::fit::cells::within_box;
use crate::fit::{FitInput, Opening, OpeningKind, PlanWall};

/// Returns this close to a jamb's line, or to a sill's or head's height,
/// lie on the reveal, metres: the opening's edges are found within a few
/// centimetres, and the returns are as noisy.
const ON_REVEAL: f64 = 0.04;
/// Reveals are sought this deep behind the face, metres: past the
/// thickest walls (as `bands`' two faces of one wall).
const DEEPEST: f64 = 0.7;
/// Returns within this of the face may be the face itself, metres.
const FACE: f64 = 0.03;
/// An opening measures the wall when this many of its reveal's returns
/// lie behind the face's noise ([`FACE`]).
const MIN_RETURNS: usize = 20;
/// Returns this close in depth are one group, metres: one scanner
/// column on a reveal seen at a slant, or a reveal seen square on.
const GAP: f64 = 0.05;
/// Fewer returns in a group are strays.
const GROUP: usize = 5;
/// An opening is filled where this many returns inside it lie within
/// [`FILLED`] of its reveal's end: blinds, a curtain, an opaque panel,
/// which end the reveal short of the wall's other face or past it.
const FILL_RETURNS: usize = 20;
const FILLED: f64 = 0.02;
/// Thinner measures are the face's own noise and a frame, not the wall,
/// metres (the thinnest partitions are 7 to 10 cm).
const THINNEST: f64 = 0.07;

/// The wall's thickness from its openings' reveals: each opening's
/// returns on its jambs (clear of its bottom and top, where a floor or
/// ceiling runs on into the room), on its sill (a window whose sill was
/// seen) and on its head (where the head was seen), in depth behind the
/// face, give where that reveal ends ([`reveal_end`]), unless something
/// fills the opening there; the wall's measure is their (upper) median. None
/// where no opening shows its reveal.
pub fn thickness(wall: &PlanWall, input: &FitInput, cell_order: Option<f64>) -> Option<f64> {
    if wall.openings.is_empty() {
        return None;
    }
    // The wall's band gives its frame: along it, and off its face.
    let face = Band::of(wall.id as usize, wall)?;
    let (lo, hi) = behind(&face);
    let stretches = match cell_order {
        Some(cell) => within_box(&input.points, lo, hi, cell),
        None => std::iter::once(0..input.points.len()).collect(),
    };
    let mut seen = vec![(Vec::new(), Vec::new()); wall.openings.len()];
    for q in stretches.iter().flat_map(|r| &input.points[r.clone()]) {
        let (u, off) = face.local([q[0], q[1]]);
        let depth = -off;
        // The face itself (most of the points here) shows no depth.
        if depth <= FACE || depth > DEEPEST {
            continue;
        }
        for (o, (reveal, inside)) in wall.openings.iter().zip(seen.iter_mut()) {
            match where_on(o, u, q[2]) {
                Some(Part::Reveal) => reveal.push(depth),
                Some(Part::Inside) => inside.push(depth),
                None => {}
            }
        }
    }
    let mut measures: Vec<f64> = seen
        .into_iter()
        .filter_map(|(mut reveal, inside)| {
            let end = reveal_end(&mut reveal)?;
            let filling = inside.iter().filter(|d| (*d - end).abs() <= FILLED).count();
            (filling < FILL_RETURNS).then_some(end)
        })
        .collect();
    if measures.is_empty() {
        return None;
    }
    measures.sort_by(f64::total_cmp);
    let median = measures[measures.len() / 2];
    tracing::trace!("wall {}: reveals end at {measures:.3?}", wall.id);
    (median >= THINNEST).then_some(median)
}

/// What of an opening a return lies on.
enum Part {
    /// A jamb, sill or head.
    Reveal,
    /// Inside the opening, clear of its reveals: a pane, blinds.
    Inside,
}

/// What of opening `o` a return at `u` along the wall and height `z`
/// lies on, if any.
fn where_on(o: &Opening, u: f64, z: f64) -> Option<Part> {
    let (u0, u1) = (o.u_start.min(o.u_end), o.u_start.max(o.u_end));
    let near = |a: f64, b: f64| (a - b).abs() <= ON_REVEAL;
    let within = |a: f64, [lo, hi]: [f64; 2], margin: f64| a > lo + margin && a < hi - margin;
    let (along, up) = ([u0, u1], [o.z_min, o.z_max]);
    let jamb = (near(u, u0) || near(u, u1)) && within(z, up, ON_REVEAL);
    let sill = o.kind == OpeningKind::Window && o.bottom_seen && near(z, o.z_min);
    let head = o.head_seen && near(z, o.z_max);
    if jamb || (within(u, along, ON_REVEAL) && (sill || head)) {
        Some(Part::Reveal)
    } else if within(u, along, 2.0 * ON_REVEAL) && within(z, up, 2.0 * ON_REVEAL) {
        Some(Part::Inside)
    } else {
        None
    }
}

/// Where one opening's reveal ends in depth: at its deepest group of
/// returns, each within [`GAP`] of the next and [`GROUP`] or more of
/// them. A reveal seen at a slant comes as a few scanner columns, each a
/// group at one depth; lone returns past the deepest are strays (mixed
/// pixels at the reveal's inner edge, things in the room in line with
/// it). `depths`: behind the face ([`FACE`]). None with too few.
fn reveal_end(depths: &mut [f64]) -> Option<f64> {
    if depths.len() < MIN_RETURNS {
        return None;
    }
    depths.sort_by(f64::total_cmp);
    let mut deepest = depths.len();
    while deepest > 0 {
        let mut first = deepest - 1;
        while first > 0 && depths[first] - depths[first - 1] <= GAP {
            first -= 1;
        }
        if deepest - first >= GROUP {
            return Some(depths[deepest - 1]);
        }
        deepest = first;
    }
    None
}

/// The plan box of `face` and the depths behind it where reveals are
/// sought.
fn behind(face: &Band) -> ([f64; 2], [f64; 2]) {
    let corners = [0.0, face.length].map(|u| {
        [FACE, DEEPEST].map(|d| {
            let q = face.at(u);
            [q[0] - d * face.normal[0], q[1] - d * face.normal[1]]
        })
    });
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for c in corners.iter().flatten() {
        for k in 0..2 {
            lo[k] = lo[k].min(c[k]);
            hi[k] = hi[k].max(c[k]);
        }
    }
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A wall along +x seen from -y (depth is +y), with `openings`.
    fn wall(openings: Vec<Opening>) -> PlanWall {
        PlanWall {
            openings,
            ..PlanWall::plain(0, [0.0, 0.0], [10.0, 0.0], [0.0, -1.0])
        }
    }

    /// A window over x 2 to 3.5, z 1 to 2.2, sill and head seen.
    fn window() -> Opening {
        Opening::window_along_x([2.0, 3.5], [1.0, 2.2])
    }

    /// Returns on the window's jambs and sill from the face back to
    /// `depths`, a column each.
    fn reveal(depths: impl Iterator<Item = f64> + Clone) -> Vec<[f64; 3]> {
        let heights = (0..10).map(|k| 1.1 + 0.1 * f64::from(k));
        let jambs = [2.0, 3.5].into_iter().flat_map(|x| {
            let depths = depths.clone();
            heights
                .clone()
                .flat_map(move |z| depths.clone().map(move |y| [x, y, z]))
        });
        let sill = (0..15).flat_map(|i| {
            let x = 2.05 + 0.1 * f64::from(i);
            depths.clone().map(move |y| [x, y, 1.0])
        });
        jambs.chain(sill).collect()
    }

    fn input(points: Vec<[f64; 3]>) -> FitInput {
        FitInput {
            setup_of: vec![0; points.len()],
            points,
            setups: vec![[2.75, -10.0, 1.5]],
        }
    }

    fn every_cm(to: f64) -> impl Iterator<Item = f64> + Clone {
        (0..=(to * 100.0).round() as i32).map(|k| f64::from(k) / 100.0)
    }

    #[test]
    fn a_windows_reveals_measure_the_wall_past_the_strays_behind_it() {
        let mut points = reveal(every_cm(0.35));
        // Mixed pixels at the reveal's inner edge, lone in depth.
        points.extend([[2.0, 0.45, 1.5], [3.5, 0.52, 1.7], [2.0, 0.61, 1.2]]);
        let t = thickness(&wall(vec![window()]), &input(points), None);
        assert!(t.is_some_and(|t| (t - 0.35).abs() < 0.005), "{t:?}");
    }

    #[test]
    fn a_reveal_seen_at_a_slant_as_a_few_columns_measures_to_its_deepest() {
        let columns = [0.0, 0.11, 0.22, 0.33].into_iter();
        let t = thickness(&wall(vec![window()]), &input(reveal(columns)), None);
        assert!(t.is_some_and(|t| (t - 0.33).abs() < 1e-9), "{t:?}");
    }

    #[test]
    fn a_window_filled_by_blinds_measures_nothing() {
        // The reveal runs on to the blinds 4 cm inside the inner face.
        let mut points = reveal(every_cm(0.39));
        for i in 0..14 {
            for k in 0..12 {
                let (x, z) = (2.1 + 0.1 * f64::from(i), 1.1 + 0.09 * f64::from(k));
                points.push([x, 0.39, z]);
            }
        }
        assert_eq!(thickness(&wall(vec![window()]), &input(points), None), None);
    }

    #[test]
    fn the_floor_through_a_door_is_no_reveal() {
        let door = Opening {
            kind: OpeningKind::Door,
            ..Opening::window_along_x([2.0, 3.5], [0.0, 2.1])
        };
        // Jambs of a 12 cm partition, and the floor on through the door.
        let mut points: Vec<[f64; 3]> = [2.0, 3.5]
            .into_iter()
            .flat_map(|x| {
                (1..20).flat_map(move |k| every_cm(0.12).map(move |y| [x, y, 0.1 * f64::from(k)]))
            })
            .collect();
        points.extend(every_cm(0.7).flat_map(|y| [[2.0, y, 0.0], [3.5, y, 0.01]]));
        let t = thickness(&wall(vec![door]), &input(points), None);
        assert!(t.is_some_and(|t| (t - 0.12).abs() < 1e-9), "{t:?}");
    }
}
