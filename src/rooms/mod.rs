//! Rooms: each story's walls as solid bands ([`bands`]), stretched to
//! meet where the beams allow ([`free_space`]), cut out of the footprint;
//! what is left, inside the building and seen by the scan, is the rooms
//! (protocol/plan.md, "Rooms"). Each side of a room says which wall it
//! runs along and whether that wall was seen there.

pub mod bands;
pub mod free_space;
mod partitions;
mod raster;
mod reflex;
mod reveals;
mod seen;
pub mod shape;

use geo::{Area, BooleanOps, Buffer, Contains, Coord, MultiPolygon, Polygon};

use geo::algorithm::buffer::{BufferStyle, LineJoin};
use rayon::prelude::*;

use crate::fit::{FitInput, Plan, PlanRoom, Reach, RoomEdge, Thickness};
use bands::Band;
use free_space::Beams;
use shape::polygon;

/// Smaller pieces are not rooms (slivers between bands), m².
const MIN_AREA: f64 = 1.0;
/// A room the scan saw has this many returns inside (as the score counts
/// a truth room seen).
pub const MIN_RETURNS: u64 = 200;
/// Half the narrowest a room can be, metres.
const NARROW: f64 = 0.2;
/// Corners with an interior angle above this (radians) stay sharp when
/// a room is shrunk and grown back.
const SHARP: f64 = 0.1;
/// A side runs along a wall's face within this, metres.
const ON_LINE: f64 = 0.02;

/// What closing the rooms takes a wall to be.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Closure {
    pub thickness: Option<Thickness>,
    /// Per story it spans, its band's run.
    pub reach: Vec<Reach>,
}

/// The rooms of `plan`, fitted to the points of `input`, and what they
/// take each wall to be (by index into `plan.walls`). `cell_order`: the
/// plan cell by which `input`'s points are sorted, if they are
/// ([`crate::fit::cells::in_cell_order`]); a room then reads only the
/// points under it.
pub fn of(plan: &Plan, input: &FitInput, cell_order: Option<f64>) -> (Vec<PlanRoom>, Vec<Closure>) {
    let clock = std::time::Instant::now();
    let mut closure = vec![Closure::default(); plan.walls.len()];
    let Some(footprint) = crate::fit::footprint::footprint(plan, input) else {
        return (Vec::new(), closure);
    };
    let heights: Vec<[f64; 2]> = plan
        .stories
        .iter()
        .map(|s| [s.floor_z, s.ceiling_z])
        .collect();
    let beams = Beams::of_stories(input, &heights);
    let fitted = story_bands(plan, input, cell_order, &beams, &footprint);
    let pieces = story_pieces_and_bands(&fitted, &beams, &footprint);
    let axes = shape::Axes::of(&footprint);
    let fitting = Fitting {
        plan,
        input,
        cell_order,
        widths: partitions::Widths::of(pieces.iter().flat_map(|(p, _)| p), axes),
    };
    let stories: Vec<(Vec<PlanRoom>, Vec<Band>)> = pieces
        .into_par_iter()
        .enumerate()
        .map(|(k, (pieces, bands))| {
            let rooms = story_rooms(&fitting, k, pieces, &bands, &beams[k]);
            (rooms, bands)
        })
        .collect();
    drop(beams);
    let mut rooms = Vec::new();
    for (k, (story, bands)) in stories.into_iter().enumerate() {
        rooms.extend(story);
        close_walls(plan, k, bands, &mut closure);
    }
    let rooms = numbered(rooms);
    tracing::debug!(
        "{} rooms: {:.3} s",
        rooms.len(),
        clock.elapsed().as_secs_f64()
    );
    (rooms, closure)
}

/// Each story's bands: the plan's walls on it, as thick as their reveals
/// tell (or as the walls they pair with), run on to where they meet, their
/// ends stacked across the stories.
fn story_bands(
    plan: &Plan,
    input: &FitInput,
    cell_order: Option<f64>,
    beams: &[Beams],
    footprint: &[[f64; 2]],
) -> Vec<Vec<Band>> {
    let revealed: Vec<Option<f64>> = plan
        .walls
        .par_iter()
        .map(|w| reveals::thickness(w, input, cell_order))
        .collect();
    let mut fitted: Vec<Vec<Band>> = beams
        .par_iter()
        .enumerate()
        .map(|(k, beams)| {
            let setups = &input.setups;
            bands::of_story(&plan.walls, &revealed, k, setups, beams, footprint)
        })
        .collect();
    bands::stack_ends(&mut fitted);
    fitted
}

/// Each story's pieces, with its bands and the inferred walls of the
/// stories above and below (inferred walls stack as partitions do).
fn story_pieces_and_bands(
    fitted: &[Vec<Band>],
    beams: &[Beams],
    footprint: &[[f64; 2]],
) -> Vec<(Vec<Polygon>, Vec<Band>)> {
    fitted
        .par_iter()
        .enumerate()
        .map(|(k, own)| {
            let mut bands = own.clone();
            let around = [k.wrapping_sub(1), k + 1]
                .into_iter()
                .filter_map(|j| fitted.get(j));
            let inferred = around.flatten().filter(|b| b.wall.is_none());
            bands.extend(bands::stacked(inferred, own, &beams[k]));
            (story_pieces(k, footprint, &bands), bands)
        })
        .collect()
}

/// What story `k`'s `bands` take their walls to be: the thickness (the
/// best told over the stories) and the run on the story.
fn close_walls(plan: &Plan, k: usize, bands: Vec<Band>, closure: &mut [Closure]) {
    for b in bands {
        let Some(wall) = b.wall else { continue };
        let t = b.thickness(&plan.walls);
        let c = &mut closure[wall];
        c.thickness = Some(c.thickness.map_or(t, |kept| bands::preferred(kept, t)));
        // Walls borrowed from the story above or below are not on it.
        if plan.walls[wall].stories.contains(&plan.stories[k].index) {
            c.reach.push(Reach {
                story: plan.stories[k].index,
                start: b.at(b.span[0]),
                end: b.at(b.span[1]),
            });
        }
    }
}

/// `rooms` in order of story, then of their first corners' rounded y and
/// x, numbered in that order.
fn numbered(mut rooms: Vec<PlanRoom>) -> Vec<PlanRoom> {
    rooms.sort_by(|a, b| {
        let key = |r: &PlanRoom| {
            (
                r.story,
                r.polygon[0][1].round() as i64,
                r.polygon[0][0].round() as i64,
            )
        };
        key(a).cmp(&key(b))
    });
    for (i, r) in rooms.iter_mut().enumerate() {
        r.id = i as u32;
    }
    rooms
}

/// Story `k`'s pieces: the footprint less the bands, inside the building.
fn story_pieces(k: usize, footprint: &[[f64; 2]], bands: &[Band]) -> Vec<Polygon> {
    let region = polygon(footprint);
    let walls = bands.iter().fold(MultiPolygon::new(Vec::new()), |all, b| {
        all.union(&MultiPolygon::new(vec![polygon(&b.corners())]))
    });
    // In front of a face seen from outside is outside the building: a
    // hedge or a car there may have its returns, and a sliver between
    // the face and the footprint's edge its area.
    let outside: Vec<Coord> = bands
        .iter()
        .filter(|b| b.outer)
        .flat_map(|b| {
            b.seen
                .iter()
                .flat_map(|s| along(*s, 1.0))
                .map(move |u| (b, u))
        })
        .map(|(b, u)| {
            let m = b.at(u);
            Coord {
                x: m[0] + 0.1 * b.normal[0],
                y: m[1] + 0.1 * b.normal[1],
            }
        })
        .collect();
    // Less what is narrower than 2 x NARROW: slivers between bands and
    // the footprint's edge, and the gaps bands leave at corners.
    let style = BufferStyle::new(-NARROW).line_join(LineJoin::Miter(SHARP));
    let opened = region.difference(&walls).buffer_with_style(style.clone());
    let style = BufferStyle::new(NARROW).line_join(LineJoin::Miter(SHARP));
    opened
        .buffer_with_style(style)
        .0
        .into_iter()
        .filter(|p| p.unsigned_area() >= MIN_AREA)
        .filter(|p| {
            let out = outside.iter().any(|c| p.contains(c));
            if out {
                tracing::trace!("story {k}: piece at {:?} is outside", first_corner(p));
            }
            !out
        })
        .collect()
}

/// What every story's rooms are fitted to.
struct Fitting<'a> {
    plan: &'a Plan,
    input: &'a FitInput,
    /// The plan cell `input` is sorted by, if it is.
    cell_order: Option<f64>,
    widths: partitions::Widths,
}

/// Story `k`'s rooms: its pieces, cut where unseen partitions stand
/// ([`partitions`]), seen.
fn story_rooms(
    fitting: &Fitting,
    k: usize,
    pieces: Vec<Polygon>,
    bands: &[Band],
    beams: &Beams,
) -> Vec<PlanRoom> {
    let &Fitting {
        plan,
        input,
        cell_order: in_cell_order,
        ref widths,
    } = fitting;
    let story = &plan.stories[k];
    let z = [story.floor_z - 0.1, story.ceiling_z + 0.1];
    let building_z = [
        plan.stories
            .first()
            .map_or(z[0], |s| s.floor_z - 0.1)
            .min(z[0]),
        plan.stories
            .last()
            .map_or(z[1], |s| s.ceiling_z + 0.1)
            .max(z[1]),
    ];
    let axes = widths.axes;
    let returns = |p: &Polygon| seen::Returns::over(p, input, in_cell_order, z, building_z, axes);
    let seen = partitions::Seen::of(&pieces, |p: &Polygon| returns(p).map_or(0, |r| r.points));
    let openings = partitions::Openings::of_story(&plan.walls, [story.floor_z, story.ceiling_z]);
    // Each piece on its own core: cut, and its returns.
    let pieces = pieces
        .into_par_iter()
        .flat_map_iter(|p| partitions::cut(p, beams, widths, &openings, &seen))
        .filter_map(|p| returns(&p).map(|r| (p, r)))
        .collect::<Vec<_>>();
    pieces
        .iter()
        .enumerate()
        .filter_map(|(i, (p, returns))| {
            let points = returns.points;
            let one_room = widths.one_room(p);
            let shown = seen::shown(p, returns, axes, seen::beside(&pieces, i), one_room)?;
            // What the returns show may be a sliver of the piece.
            let room = (points >= MIN_RETURNS && shown.unsigned_area() >= MIN_AREA)
                .then(|| room(plan, k, shown, points, bands));
            if room.is_none() {
                tracing::trace!(
                    "story {k}: piece at {:?} of {:.1} m² has {points} returns",
                    first_corner(p),
                    p.unsigned_area()
                );
            }
            room
        })
        .collect()
}

/// Points along `[a, b]` at most `step` apart, its ends and middle
/// among them.
fn along([a, b]: [f64; 2], step: f64) -> impl Iterator<Item = f64> {
    let n = ((b - a) / step).ceil().max(2.0) as usize;
    (0..=n).map(move |i| a + (b - a) * i as f64 / n as f64)
}

fn first_corner(p: &Polygon) -> Option<(f64, f64)> {
    p.exterior().0.first().map(|c| (c.x, c.y))
}

/// A room of story `k` from its piece `p`: counter-clockwise, its sides
/// told by the bands they run along.
fn room(plan: &Plan, k: usize, p: Polygon, points: u64, bands: &[Band]) -> PlanRoom {
    let ring = without_straight_vertices(shape::ring(&p));
    let n = ring.len();
    let mut seen_length = 0.0;
    let mut perimeter = 0.0;
    let edges = (0..n)
        .map(|i| {
            let (a, b) = (ring[i], ring[(i + 1) % n]);
            let len = (b[0] - a[0]).hypot(b[1] - a[1]);
            let (edge, seen) = side(plan, a, b, bands);
            perimeter += len;
            seen_length += seen;
            edge
        })
        .collect();
    PlanRoom {
        id: 0,
        story: k,
        polygon: ring
            .iter()
            .map(|q| q.map(|v| (v * 1000.0).round() / 1000.0))
            .collect(),
        area: (p.unsigned_area() * 100.0).round() / 100.0,
        edges,
        confidence: if perimeter > 0.0 {
            ((seen_length / perimeter) * 100.0).round() / 100.0
        } else {
            0.0
        },
        points,
    }
}

/// `ring` less the vertices where it goes straight on (within 1 cm).
fn without_straight_vertices(mut ring: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    let mut k = 0;
    while ring.len() > 3 && k < ring.len() {
        let n = ring.len();
        let (p, q, r) = (ring[(k + n - 1) % n], ring[k], ring[(k + 1) % n]);
        let base = (r[0] - p[0]).hypot(r[1] - p[1]).max(1e-9);
        let off = ((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])).abs() / base;
        if off < 0.01 {
            ring.remove(k);
        } else {
            k += 1;
        }
    }
    ring
}

/// The wall side `a`-`b` runs along, and how much of it was seen: a
/// band's face (seen if the wall was seen along most of it), else a
/// band's back (at an assumed or measured thickness: not seen), else
/// none (the footprint's edge, inferred).
fn side(plan: &Plan, a: [f64; 2], b: [f64; 2], bands: &[Band]) -> (RoomEdge, f64) {
    let len = (b[0] - a[0]).hypot(b[1] - a[1]);
    let on = |band: &&Band, off: f64| {
        (band.local(a).1 - off).abs() < ON_LINE && (band.local(b).1 - off).abs() < ON_LINE
    };
    if let Some(band) = bands.iter().find(|band| on(band, 0.0)) {
        let (x, y) = (band.local(a).0, band.local(b).0);
        let (u0, u1) = (x.min(y), x.max(y));
        let seen: f64 = band
            .seen
            .iter()
            .map(|s| (s[1].min(u1) - s[0].max(u0)).max(0.0))
            .sum();
        let edge = RoomEdge {
            wall: band.wall.map(|w| plan.walls[w].id),
            seen: seen >= 0.5 * len,
        };
        return (edge, seen);
    }
    let back = bands.iter().find(|band| on(band, -band.thickness));
    let edge = RoomEdge {
        wall: back.and_then(|band| band.wall).map(|w| plan.walls[w].id),
        seen: false,
    };
    (edge, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::PlanWall;

    fn wall(id: u32, start: [f64; 2], end: [f64; 2], normal: [f64; 2]) -> PlanWall {
        PlanWall::plain(id, start, end, normal)
    }

    /// A 10 x 6 m building seen from the south: the facade from outside,
    /// the back and side walls from inside, and a partition at x = 5 seen
    /// from the west over its first 3.7 m only; ceiling points fill both
    /// rooms.
    fn two_rooms() -> (Plan, FitInput) {
        let walls = vec![
            wall(0, [0.0, 0.0], [10.0, 0.0], [0.0, -1.0]),
            wall(1, [0.3, 6.0], [9.7, 6.0], [0.0, -1.0]),
            wall(2, [0.3, 0.3], [0.3, 6.0], [1.0, 0.0]),
            wall(3, [9.7, 0.3], [9.7, 6.0], [-1.0, 0.0]),
            wall(4, [5.0, 0.3], [5.0, 4.0], [-1.0, 0.0]),
        ];
        let plan = crate::suggest::one_story_plan(walls, Vec::new());
        let mut points = Vec::new();
        for i in 0..38 {
            for j in 0..22 {
                let (x, y) = (0.45 + i as f64 * 0.25, 0.45 + j as f64 * 0.25);
                if (x - 5.07).abs() > 0.15 {
                    points.push([x, y, 3.0]);
                }
            }
        }
        let input = FitInput {
            setup_of: vec![0; points.len()],
            points,
            setups: vec![[5.0, -10.0, 1.5]],
        };
        (plan, input)
    }

    /// A second story over the first, 3.4 to 6.4 m, every wall on both.
    fn with_a_story_above(plan: &mut Plan) {
        let mut upper = plan.stories[0].clone();
        upper.index = 1;
        upper.floor_z = 3.4;
        upper.floor_range = [3.4, 3.4];
        upper.ceiling_z = 6.4;
        plan.stories.push(upper);
        for w in &mut plan.walls {
            w.stories = vec![0, 1];
        }
    }

    #[test]
    fn a_partition_seen_in_part_closes_two_rooms_on_the_walls_it_lines_up_with() {
        let (plan, input) = two_rooms();
        let (rooms, closure) = of(&plan, &input, None);
        let thickness: Vec<_> = closure.iter().map(|c| c.thickness).collect();
        assert_eq!(rooms.len(), 2, "{rooms:?}");
        // The facade's body is assumed 30 cm thick, the partition's 15 cm.
        let assumed = |value| {
            Some(Thickness {
                value,
                source: crate::fit::ThicknessSource::Assumed,
                other_face: None,
            })
        };
        assert_eq!((thickness[0], thickness[4]), (assumed(0.30), assumed(0.15)));
        // The partition, seen from y 0.3 to 4.0, runs on through the
        // facade's body and to the back wall's face: its corners close.
        let reach = closure[4].reach.as_slice();
        let near = |p: [f64; 2], q: [f64; 2]| (p[0] - q[0]).hypot(p[1] - q[1]) < 1e-9;
        assert!(
            matches!(reach, [r] if r.story == 0 && near(r.start, [5.0, 0.0]) && near(r.end, [5.0, 6.0])),
            "{reach:?}"
        );
        let (west, east) = (&rooms[0], &rooms[1]);
        assert!((west.area - 4.7 * 5.7).abs() < 0.05, "{}", west.area);
        assert!((east.area - 4.55 * 5.7).abs() < 0.05, "{}", east.area);
        let side = |r: &PlanRoom, wall: u32| r.edges.iter().find(|e| e.wall == Some(wall)).copied();
        // The west room runs along the partition's face, seen over most of
        // it; the east room along its back, which was not seen.
        assert_eq!(
            side(west, 4),
            Some(RoomEdge {
                wall: Some(4),
                seen: true
            })
        );
        assert_eq!(
            side(east, 4),
            Some(RoomEdge {
                wall: Some(4),
                seen: false
            })
        );
        // The facade's inner face was never seen: no side of it is seen.
        assert_eq!(side(west, 0).map(|e| e.seen), Some(false));
        for r in &rooms {
            assert_eq!(r.edges.len(), r.polygon.len());
            let twice: f64 = (0..r.polygon.len())
                .map(|i| {
                    let (a, b) = (r.polygon[i], r.polygon[(i + 1) % r.polygon.len()]);
                    a[0] * b[1] - b[0] * a[1]
                })
                .sum();
            assert!(twice > 0.0, "counter-clockwise");
        }
    }

    #[test]
    fn a_partition_seen_on_the_ground_story_only_stands_two_stories_up_where_no_beam_crossed() {
        // Three stories of the two-room building, their ceilings seen in
        // both rooms; the partition was seen on the ground story only.
        let (mut plan, mut input) = two_rooms();
        with_a_story_above(&mut plan);
        let mut top = plan.stories[1].clone();
        (top.index, top.floor_z, top.ceiling_z) = (2, 6.8, 9.8);
        top.floor_range = [6.8, 6.8];
        plan.stories.push(top);
        for w in &mut plan.walls {
            w.stories = if w.id == 4 { vec![0] } else { vec![0, 1, 2] };
        }
        let ground: Vec<[f64; 3]> = input.points.clone();
        for z in [6.4, 9.8] {
            input.points.extend(ground.iter().map(|p| [p[0], p[1], z]));
        }
        input.setup_of = vec![0; input.points.len()];
        let (rooms, _) = of(&plan, &input, None);
        let per_story: Vec<usize> = (0..3)
            .map(|k| rooms.iter().filter(|r| r.story == k).count())
            .collect();
        assert_eq!(per_story, vec![2, 2, 2], "{rooms:?}");
    }

    #[test]
    fn a_room_above_runs_as_deep_as_the_room_below_shows() {
        // Two stories of the two-room building; the upper story's returns
        // reach only 2 m in (beams rise through its windows), the lower
        // story's the whole depth.
        let (mut plan, mut input) = two_rooms();
        with_a_story_above(&mut plan);
        let above: Vec<[f64; 3]> = input
            .points
            .iter()
            .filter(|p| p[1] < 2.0)
            .flat_map(|p| [[p[0], p[1], 6.4], [p[0] + 0.1, p[1], 6.4]])
            .collect();
        input.setup_of.extend(vec![0; above.len()]);
        input.points.extend(above);
        let (rooms, _) = of(&plan, &input, None);
        let area = |story: usize| -> f64 {
            rooms
                .iter()
                .filter(|r| r.story == story)
                .map(|r| r.area)
                .sum()
        };
        assert_eq!(rooms.iter().filter(|r| r.story == 1).count(), 2);
        assert!(
            (area(1) - area(0)).abs() < 0.05,
            "{} vs {}",
            area(1),
            area(0)
        );
    }

    #[test]
    fn a_partition_ends_upstairs_where_the_beams_downstairs_showed_its_end() {
        // Two stories of the two-room building. Downstairs, beams from a
        // setup west of it pass the partition's end (y 4) on to the east
        // wall; upstairs no beam goes there, and the partition would run
        // on to the back wall, splitting the story's one room in two.
        let (mut plan, mut input) = two_rooms();
        with_a_story_above(&mut plan);
        let above: Vec<[f64; 3]> = input.points.iter().map(|p| [p[0], p[1], 6.4]).collect();
        input.setup_of.extend(vec![0; above.len()]);
        input.points.extend(above);
        input.setups.push([-10.0, 5.0, 1.5]);
        for i in 0..17 {
            for k in 0..7 {
                input
                    .points
                    .push([9.6, 4.2 + 0.1 * i as f64, 1.0 + 0.25 * k as f64]);
                input.setup_of.push(1);
            }
        }
        let (rooms, closure) = of(&plan, &input, None);
        let count = |story: usize| rooms.iter().filter(|r| r.story == story).count();
        assert_eq!((count(0), count(1)), (1, 1), "{rooms:?}");
        let ends: Vec<f64> = closure[4].reach.iter().map(|r| r.end[1]).collect();
        assert!(
            ends.iter().all(|y| (y - ends[0]).abs() < 1e-9 && *y < 4.6),
            "{ends:?}"
        );
    }

    #[test]
    fn a_partition_seen_from_both_sides_is_as_thick_as_its_faces_are_apart() {
        let (mut plan, input) = two_rooms();
        plan.walls
            .push(wall(5, [5.12, 0.3], [5.12, 3.5], [1.0, 0.0]));
        let (rooms, closure) = of(&plan, &input, None);
        let thickness: Vec<_> = closure.iter().map(|c| c.thickness).collect();
        assert_eq!(rooms.len(), 2, "{rooms:?}");
        let t = thickness[4].unwrap();
        assert_eq!(
            (t.source, t.other_face),
            (crate::fit::ThicknessSource::Measured, Some(5))
        );
        assert!((t.value - 0.12).abs() < 1e-9, "{}", t.value);
        assert_eq!(thickness[5].unwrap().other_face, Some(4));
    }

    #[test]
    fn a_face_ending_where_beams_pass_on_along_its_line_ends_on_an_inferred_wall() {
        // The partition stands in line with the scanner, which never sees
        // it; a face across the west room, seen up to x 4.93, shows where
        // it stands: past that end, beams pass on into the east room.
        let (mut plan, input) = two_rooms();
        plan.walls.pop();
        plan.walls
            .push(wall(4, [0.3, 4.0], [4.93, 4.0], [0.0, -1.0]));
        let (rooms, _) = of(&plan, &input, None);
        // The west room south of the face, and the east room; the strip
        // north of the face has too few returns to be a room seen.
        assert_eq!(rooms.len(), 2, "{rooms:?}");
        assert!(
            (rooms[0].area - 4.63 * 3.7).abs() < 0.05,
            "{}",
            rooms[0].area
        );
        let east = rooms
            .iter()
            .find(|r| r.polygon.iter().all(|p| p[0] > 4.9))
            .expect("an east room");
        assert!((east.area - 4.62 * 5.7).abs() < 0.05, "{}", east.area);
        // Its west side was inferred: no plan wall, not seen.
        let west_side = east
            .edges
            .iter()
            .zip(&east.polygon)
            .zip(east.polygon.iter().cycle().skip(1))
            .find(|((_, a), b)| (a[0] - b[0]).abs() < 1e-6 && a[0] < 5.2)
            .map(|((e, _), _)| *e);
        assert_eq!(
            west_side,
            Some(RoomEdge {
                wall: None,
                seen: false
            })
        );
    }

    #[test]
    fn a_wall_inferred_on_one_story_stands_on_the_next_where_its_beams_allow() {
        let (mut plan, mut input) = two_rooms();
        plan.walls.pop();
        plan.walls
            .push(wall(4, [0.3, 4.0], [4.93, 4.0], [0.0, -1.0]));
        with_a_story_above(&mut plan);
        // Upstairs, the face across the west room is not there.
        plan.walls[4].stories = vec![0];
        let above: Vec<[f64; 3]> = input.points.iter().map(|p| [p[0], p[1], 6.4]).collect();
        input.setup_of.extend(vec![0; above.len()]);
        input.points.extend(above);
        let (rooms, _) = of(&plan, &input, None);
        assert_eq!(
            rooms.iter().filter(|r| r.story == 1).count(),
            2,
            "{rooms:?}"
        );
    }

    #[test]
    fn faces_meeting_at_the_inner_corner_of_an_l_shaped_room_stop_there() {
        // A 10 x 10 m building less its north-east quarter. The notch's
        // two faces are seen from inside, far from the corner they meet
        // at (5, 5); no beam crosses where either would run on past it.
        let walls = vec![
            wall(0, [0.0, 0.0], [10.0, 0.0], [0.0, -1.0]),
            wall(1, [0.3, 0.3], [0.3, 9.7], [1.0, 0.0]),
            wall(2, [9.7, 0.3], [9.7, 5.0], [-1.0, 0.0]),
            wall(3, [0.3, 9.7], [5.0, 9.7], [0.0, -1.0]),
            wall(4, [7.0, 5.0], [9.7, 5.0], [0.0, -1.0]),
            wall(5, [5.0, 7.0], [5.0, 9.7], [-1.0, 0.0]),
        ];
        let plan = crate::suggest::one_story_plan(walls, Vec::new());
        // Ceiling returns over the L: the south from a scanner to the
        // south, the north-west from one to the west.
        let (mut points, mut setup_of) = (Vec::new(), Vec::new());
        for i in 0..37 {
            for j in 0..37 {
                let (x, y) = (0.45 + i as f64 * 0.25, 0.45 + j as f64 * 0.25);
                if y < 4.9 || x < 4.9 {
                    points.push([x, y, 3.0]);
                    setup_of.push(u32::from(y >= 4.9));
                }
            }
        }
        let input = FitInput {
            points,
            setup_of,
            setups: vec![[5.0, -10.0, 1.5], [-10.0, 7.5, 1.5]],
        };
        let (rooms, _) = of(&plan, &input, None);
        assert_eq!(rooms.len(), 1, "{rooms:?}");
        assert!(
            (rooms[0].area - (9.4 * 4.7 + 4.7 * 4.7)).abs() < 0.1,
            "{}",
            rooms[0].area
        );
        assert_eq!(rooms[0].polygon.len(), 6, "{:?}", rooms[0].polygon);
    }

    #[test]
    fn beams_through_where_the_partition_would_run_leave_one_room() {
        let (plan, mut input) = two_rooms();
        // A second scanner inside the east room whose beams cross x = 5
        // at y 3.9 to 5.4, into the west room: wider than a door.
        input.setups.push([9.0, 5.0, 1.5]);
        for k in 0..40 {
            input.points.push([2.0, 3.0 + k as f64 * 0.07, 2.0]);
            input.setup_of.push(1);
        }
        let (rooms, _) = of(&plan, &input, None);
        assert_eq!(rooms.len(), 1, "{rooms:?}");
    }

    #[test]
    fn mixed_pixels_at_door_jambs_do_not_open_the_wall_they_are_in() {
        let (plan, mut input) = two_rooms();
        // From inside the east room, three lone columns of returns past
        // where the partition runs (at y 4.3, 5.0 and 5.6: wider apart
        // than a door), each at every height of one edge.
        input.setups.push([9.0, 5.0, 1.5]);
        for y in [4.3, 5.0, 5.6] {
            for k in 0..12 {
                // Past x = 5 on the line from the setup through (5, y).
                let t = 1.5;
                input
                    .points
                    .push([9.0 - 4.0 * t, 5.0 + (y - 5.0) * t, 0.4 + 0.2 * k as f64]);
                input.setup_of.push(1);
            }
        }
        let (rooms, _) = of(&plan, &input, None);
        assert_eq!(rooms.len(), 2, "{rooms:?}");
    }

    /// A 10 m long building `depth` deep inside, seen from the south, with
    /// ceiling returns only through one door's width (x 4 to 5).
    fn seen_through_a_door(depth: f64) -> Vec<PlanRoom> {
        let back = 0.3 + depth;
        let walls = vec![
            wall(0, [0.0, 0.0], [10.0, 0.0], [0.0, -1.0]),
            wall(1, [0.3, back], [9.7, back], [0.0, -1.0]),
            wall(2, [0.3, 0.3], [0.3, back], [1.0, 0.0]),
            wall(3, [9.7, 0.3], [9.7, back], [-1.0, 0.0]),
        ];
        let plan = crate::suggest::one_story_plan(walls, Vec::new());
        let mut points = Vec::new();
        for i in 0..20 {
            for j in 0..40 {
                points.push([4.0 + i as f64 * 0.05, 0.35 + j as f64 * depth / 41.0, 3.0]);
            }
        }
        let input = FitInput {
            setup_of: vec![0; points.len()],
            points,
            setups: vec![[4.5, -10.0, 1.5]],
        };
        of(&plan, &input, None).0
    }

    #[test]
    fn a_room_seen_through_a_door_is_cut_past_its_returns_but_a_corridor_runs_on() {
        // 5.7 m deep: a room, which an unseen partition may close; what
        // lies far past its returns is not taken to be it.
        let room = seen_through_a_door(5.7);
        assert_eq!(room.len(), 1, "{room:?}");
        // The returns span x 4 to 4.95; as much again each side.
        assert!(
            (room[0].area - 3.0 * 0.95 * 5.7).abs() < 0.1,
            "{}",
            room[0].area
        );
        assert!(
            room[0].edges.iter().any(|e| e.wall.is_none()),
            "the cuts are inferred"
        );
        // 1.8 m deep: a corridor, which runs on to the walls that end it.
        let corridor = seen_through_a_door(1.8);
        assert_eq!(corridor.len(), 1, "{corridor:?}");
        assert!(
            (corridor[0].area - 9.4 * 1.8).abs() < 0.1,
            "{}",
            corridor[0].area
        );
    }

    #[test]
    fn a_room_without_returns_gets_no_polygon() {
        let (plan, mut input) = two_rooms();
        let keep: Vec<bool> = input.points.iter().map(|p| p[0] < 5.0).collect();
        let mut k = keep.iter();
        input.points.retain(|_| *k.next().unwrap_or(&false));
        input.setup_of.truncate(input.points.len());
        let (rooms, _) = of(&plan, &input, None);
        assert_eq!(rooms.len(), 1, "{rooms:?}");
        assert!(rooms[0].polygon.iter().all(|p| p[0] <= 5.0));
    }

    /// A band from `a` to `b`, seen along all of it from the `normal` side.
    fn band(a: [f64; 2], b: [f64; 2], normal: [f64; 2], outer: bool) -> Band {
        let length = (b[0] - a[0]).hypot(b[1] - a[1]);
        Band {
            wall: Some(0),
            origin: a,
            dir: [(b[0] - a[0]) / length, (b[1] - a[1]) / length],
            normal,
            length,
            seen: vec![[0.0, length]],
            span: [0.0, length],
            thickness: 0.3,
            other_face: None,
            revealed: false,
            outer,
            free: [false; 2],
        }
    }

    #[test]
    fn whatever_lies_in_front_of_a_face_seen_from_outside_is_outside() {
        // The footprint reaches 1 m in front of the facade (a hedge's
        // face set it), where a garden wall at x = 4 parts the strip in
        // two: both parts are outside, not only the one in front of the
        // facade's middle.
        let footprint = [[0.0, -1.0], [10.0, -1.0], [10.0, 6.0], [0.0, 6.0]];
        let bands = [
            band([0.0, 0.0], [10.0, 0.0], [0.0, -1.0], true),
            band([4.0, -1.0], [4.0, 0.0], [1.0, 0.0], false),
        ];
        let pieces = story_pieces(0, &footprint, &bands);
        assert_eq!(pieces.len(), 1, "{pieces:?}");
        assert!((pieces[0].unsigned_area() - 10.0 * 5.7).abs() < 0.01);
    }
}
