//! Story and wall fitting, measured against simulator ground truth with
//! the metric of protocol/score.md, and on the real room scan.

mod common;

use common::{fenestra, fixture, path_str, stderr};
use fenestra::building::{Building, Realism};
use fenestra::cloud::Scan;
use fenestra::fit::{FitInput, FloorSource, Method, Plan, PositionFrom, ThicknessSource, fit};
use fenestra::io;
use fenestra::raycast::point_in_polygon;
use fenestra::score::fixture::{realistic, small_scan};
use fenestra::score::{Score, score};
use fenestra::simulate::Truth;

const FIXTURES: [&str; 9] = [
    "a_office",
    "b_hallway",
    "c_four_sides",
    "d_rotated",
    "e_obstructed",
    "f_raw_street",
    "g_sparse_views",
    "h_room_inside",
    "i_corner_stripe",
];

/// Recall and precision pooled over fixtures: weighted by faces and walls.
#[derive(Default)]
struct Pooled {
    recalled: f64,
    counted: f64,
    precise: f64,
    detected: f64,
}

impl Pooled {
    fn add(&mut self, s: &Score) {
        let o = &s.overall;
        self.recalled += o.recall * o.truth_walls as f64;
        self.counted += o.truth_walls as f64;
        self.precise += o.precision * o.detected_walls as f64;
        self.detected += o.detected_walls as f64;
    }

    fn at_least(&self, recall: f64, precision: f64) {
        let (r, p) = (self.recalled / self.counted, self.precise / self.detected);
        assert!(r >= recall, "pooled recall {r:.3}");
        assert!(p >= precision, "pooled precision {p:.3}");
    }
}

/// What every plan must hold to of floors, walls per face and openings,
/// clean or with realism (protocol/plan.md, protocol/score.md).
fn assert_complete_and_honest(name: &str, s: &Score) {
    let o = &s.overall;
    assert!(
        o.fragmentation.is_none_or(|f| f <= 1.2),
        "{name}: {:?} walls per face",
        o.fragmentation
    );
    for f in &s.floors {
        let range = f.range.expect("every story has a floor range");
        assert!(
            f.in_range,
            "{name}: story {} floor {:?} misses {}",
            f.story, range, f.truth_z
        );
        assert!(
            range[1] - range[0] <= 0.6 + 1e-9,
            "{name}: floor range {range:?}"
        );
        if f.source == Some(FloorSource::Seen) {
            assert!(
                f.error.unwrap().abs() <= 0.05,
                "{name}: seen floor off by {:?}",
                f.error
            );
        }
    }
    let op = &s.openings;
    assert!(op.recall >= 0.9, "{name}: opening recall {:.2}", op.recall);
    // What the plan says it saw of sills and heads is within 5 cm.
    for (what, cm) in [("sill", op.max_seen_sill_cm), ("head", op.max_seen_head_cm)] {
        assert!(
            cm.unwrap_or(0.0) <= 5.0,
            "{name}: a seen {what} off by {cm:?} cm"
        );
    }
    assert!(
        op.facade_precision >= 0.9,
        "{name}: facade opening precision {:.2}",
        op.facade_precision
    );

    assert_eq!(
        op.windows_as_window, op.windows_matched,
        "{name}: windows taken for doors"
    );
    assert_eq!(
        op.doors_as_door, op.doors_matched,
        "{name}: doors taken for windows"
    );
}

fn building(name: &str) -> Building {
    Building::load(&fixture(&format!("buildings/{name}.toml"))).unwrap()
}

fn simulate_small(name: &str) -> (FitInput, Truth) {
    small_scan(building(name), 1)
}

fn scored(name: &str, method: Method) -> (Plan, Score) {
    let (input, truth) = simulate_small(name);
    let plan = fit(&input, method);
    let s = score(&plan, &truth);
    (plan, s)
}

#[test]
fn default_method_on_every_small_fixture() {
    let mut pooled = Pooled::default();
    for name in FIXTURES {
        let (_, s) = scored(name, Method::Default);
        let o = &s.overall;
        eprintln!(
            "{name}: stories {}/{}, recall {:.3}, precision {:.3}, offset {:?} cm, angle {:?} deg, explained {:.3}",
            s.plan_stories,
            s.truth_stories,
            o.recall,
            o.precision,
            o.median_offset_cm,
            o.median_angle_deg,
            s.explained
        );
        // Stories exact, ceilings within 2 cm.
        assert_eq!(s.plan_stories, s.truth_stories, "{name}: stories");
        assert!(
            s.stories
                .iter()
                .all(|st| st.ceiling_error.is_some_and(|e| e.abs() < 0.02)),
            "{name}: ceilings"
        );
        // Sub-centimetre offsets and sub-0.2-degree angles (registration error
        // of the four-setup building included).
        assert!(o.median_offset_cm.unwrap() <= 1.0, "{name}: offset");
        assert!(o.median_angle_deg.unwrap() <= 0.2, "{name}: angle");
        assert!(o.precision >= 0.95, "{name}: precision {:.3}", o.precision);
        assert!(o.recall >= 0.95, "{name}: recall {:.3}", o.recall);
        // The street scans hold ground and trees, the inside scan furniture
        // near the scanner, which no plane explains.
        let cluttered = ["f_raw_street", "g_sparse_views", "h_room_inside"].contains(&name);
        let explained = if cluttered { 0.8 } else { 0.95 };
        assert!(
            s.explained >= explained,
            "{name}: explained {:.3}",
            s.explained
        );
        assert_complete_and_honest(name, &s);
        pooled.add(&s);
    }
    pooled.at_least(0.95, 0.98);
}

/// Where the walls are complete, the rooms are: the office's offices on
/// every story (through their windows) and the four-sided building's four
/// rooms per story, closed on the partitions found, within 5 % of their
/// area (protocol/score.md, "Rooms").
#[test]
fn rooms_close_where_the_walls_are_complete() {
    for name in ["a_office", "c_four_sides"] {
        let (plan, s) = scored(name, Method::Default);
        let r = &s.rooms;
        eprintln!("{name}: rooms {r:?}");
        assert!(r.truth_seen >= 8, "{name}: {} rooms seen", r.truth_seen);
        assert!(r.recall >= 0.9, "{name}: room recall {:.2}", r.recall);
        assert!(
            r.precision >= 0.9,
            "{name}: room precision {:.2}",
            r.precision
        );
        assert!(
            r.median_area_error.is_some_and(|e| e <= 0.05),
            "{name}: {r:?}"
        );
        for room in &plan.rooms {
            assert_eq!(
                room.edges.len(),
                room.polygon.len(),
                "{name}: one edge per side"
            );
            assert!(room.points >= 200 && room.area > 1.0, "{name}: {room:?}");
            // A side that runs along no wall was inferred, never seen.
            assert!(room.edges.iter().all(|e| e.wall.is_some() || !e.seen));
        }
    }
}

/// Generated 11's and 38's partitions have a door by their end, seen as
/// stripes of a few scanner columns there with its lintel seen over it:
/// a door, not beams grazing past the wall's end.
#[test]
fn doors_by_a_partitions_end_are_openings() {
    for seed in [11, 38] {
        let (input, truth) = small_scan(Building::generated(seed), 1);
        let s = score(&fit(&input, Method::Default), &truth);
        let o = &s.openings;
        assert!(o.recall >= 0.94, "generated {seed}: recall {:.3}", o.recall);
        assert!(
            o.doors_matched >= 2,
            "generated {seed}: {} doors",
            o.doors_matched
        );
        assert_eq!(o.doors_as_door, o.doors_matched, "generated {seed}");
        assert!(o.facade_precision >= 0.95, "generated {seed}");
    }
}

/// i_corner_stripe's east room is seen only through the narrow window
/// at its corner, beside the west room: two pieces beside each other
/// along the facade tell the building's room width, so the east room is
/// one room along it and runs to its partition, not a strip as far again
/// as its returns (b_hallway's two rows of rooms, side by side across,
/// tell none: `rooms::partitions` tests it).
#[test]
fn a_room_seen_through_its_corner_window_runs_to_its_partition() {
    for realism in [false, true] {
        let b = building("i_corner_stripe");
        let b = if realism { realistic(b, 13.7) } else { b };
        let (input, truth) = small_scan(b, 1);
        let r = score(&fit(&input, Method::Default), &truth).rooms;
        assert!(
            r.recall >= 0.999 && r.precision >= 0.999,
            "realism {realism}: {r:?}"
        );
        assert!(r.median_area_error.is_some_and(|e| e <= 0.05), "{r:?}");
    }
}

/// Scanner realism (noise by range and incidence, mixed pixels, glass
/// returns and ghosts, bowed and leaning walls, registration error) on
/// every fixture, turned by a non-integer angle.
#[test]
fn with_realism_and_turned_every_fixture_keeps_its_walls_floors_and_openings() {
    let mut pooled = Pooled::default();
    let mut unseen = 0;
    for name in FIXTURES {
        let (input, truth) = small_scan(realistic(building(name), 13.7), 1);
        let plan = fit(&input, Method::Default);
        let s = score(&plan, &truth);
        let o = &s.overall;
        eprintln!(
            "{name} with realism: recall {:.3}, precision {:.3}, {:?} walls per face, angle {:?} deg",
            o.recall, o.precision, o.fragmentation, o.median_angle_deg
        );
        assert_eq!(s.plan_stories, s.truth_stories, "{name}: stories");
        assert!(o.recall >= 0.85, "{name}: recall {:.3}", o.recall);
        assert!(o.precision >= 0.95, "{name}: precision {:.3}", o.precision);
        assert!(o.median_angle_deg.unwrap() <= 0.3, "{name}: angle");
        assert_complete_and_honest(name, &s);
        unseen += plan.walls.iter().filter(|w| !w.unseen.is_empty()).count();
        pooled.add(&s);
    }
    pooled.at_least(0.97, 0.98);
    // Walls seen as stripes through windows are one wall each, with the
    // stretches between the stripes said to be unseen.
    assert!(unseen > 0);
}

/// Buildings drawn at random (`fenestra generate`), which nothing was
/// tuned to: raised floors whose ceilings no beam reaches, trees, hedges
/// and cars at the kerb, L footprints, one to three setups.
#[test]
fn generated_buildings_keep_their_stories_and_walls() {
    let mut pooled = Pooled::default();
    for seed in 1..=6 {
        let (input, truth) = small_scan(Building::generated(seed), 1);
        let s = score(&fit(&input, Method::Default), &truth);
        eprintln!(
            "generated {seed}: recall {:.3}, precision {:.3}",
            s.overall.recall, s.overall.precision
        );
        assert_eq!(s.plan_stories, s.truth_stories, "generated {seed}: stories");
        pooled.add(&s);
    }
    pooled.at_least(0.93, 0.95);
}

/// Realism draws that lost stories or walls (`fenestra simulate --variant
/// small --realism`, seed 1): generated 80, whose ceiling no beam
/// reached, has mirror ghosts in its windows 1.3 m over its returns' top,
/// and lost every wall to a ceiling put under them. Generated 34's
/// ground story hid its ceiling, and a dozen strays in its slab split
/// the empty band that tells it; its side wall leans over both stories,
/// its points spread across its band. Each keeps its stories and walls.
#[test]
fn realism_draws_with_ghosts_over_a_hidden_ceiling_or_a_leaning_wall_keep_their_walls() {
    for seed in [80, 34] {
        let (input, truth) = realism_draw(seed, 1);
        let s = score(&fit(&input, Method::Default), &truth);
        let o = &s.overall;
        assert_eq!(s.plan_stories, s.truth_stories, "generated {seed}");
        assert!(
            o.recall >= 0.999,
            "generated {seed}: recall {:.3}",
            o.recall
        );
    }
}

/// Generated `seed` as `fenestra generate` writes it, to three decimals.
fn generated_as_written(seed: u64) -> Building {
    let text = toml::to_string(&Building::generated(seed)).unwrap();
    Building::parse(&text, "generated").unwrap()
}

/// Generated `seed` scanned with its realism (or the field preset), draw
/// `draw`, as `fenestra simulate --realism --seed DRAW` scans it.
fn realism_draw(seed: u64, draw: u64) -> (FitInput, Truth) {
    let b = generated_as_written(seed);
    let r = b.realism.unwrap_or_else(Realism::field);
    small_scan(b.with_realism(r), draw)
}

/// Every truth wall found, and no wall that is none.
fn assert_every_wall_and_no_other(case: &str, s: &Score) {
    let o = &s.overall;
    assert!(
        o.recall >= 0.999 && o.precision >= 0.999,
        "{case}: recall {:.3}, precision {:.3}",
        o.recall,
        o.precision
    );
}

/// `b` with `extra` more stories on top, each a copy of its top story:
/// its windows, partitions and furniture.
fn with_stories_on_top(mut b: Building, extra: usize) -> Building {
    let top = b.stories.len() - 1;
    let story = b.stories[top].clone();
    let slab = if top > 0 {
        story.floor - b.stories[top - 1].ceiling
    } else {
        0.35
    };
    let round = |v: f64| (v * 1000.0).round() / 1000.0;
    for _ in 0..extra {
        let floor = round(b.stories.last().map_or(0.0, |s| s.ceiling) + slab);
        let ceiling = round(floor + story.ceiling - story.floor);
        b.stories
            .push(fenestra::building::model::Story { floor, ceiling });
    }
    let added: Vec<usize> = (top + 1..=top + extra).collect();
    for w in &mut b.windows {
        if w.stories.contains(&top) {
            w.stories.extend(&added);
        }
    }
    for w in &mut b.interior_walls {
        if w.stories.contains(&top) {
            w.stories.extend(&added);
        }
    }
    let on_top: Vec<_> = b
        .furniture
        .iter()
        .filter(|f| f.story == top)
        .cloned()
        .collect();
    for &s in &added {
        b.furniture
            .extend(on_top.iter().map(|f| fenestra::building::model::Furniture {
                story: s,
                ..f.clone()
            }));
    }
    b
}

/// Generated 22 with two more stories: a partition seen through the
/// ground story's glass door, its top hidden by the lintel, shows a few
/// of its points through the windows of the stories above too. Its top
/// is where its highest run ends, and the lintel hides it: the wall is in
/// the ground story. (Of the 11 faces, one is missed, as in the building
/// of three stories: a partition seen along 276 returns through a window.)
#[test]
fn a_walls_top_is_its_highest_run_not_the_points_strewn_above_it() {
    let (input, truth) = small_scan(with_stories_on_top(generated_as_written(22), 2), 1);
    let s = score(&fit(&input, Method::Default), &truth);
    assert_eq!((s.plan_stories, s.truth_stories), (5, 5));
    assert!(
        s.overall.recall >= 0.9 && s.overall.precision >= 0.999,
        "recall {:.3}, precision {:.3}",
        s.overall.recall,
        s.overall.precision
    );
}

/// The jambs of windows stacked story on story lie on one vertical plane
/// across the facade's thickness, and a cabinet's side may lie on it a
/// few metres in (generated 17 and 59, realism draws 1 and 2). Without
/// the points in the facade's reveals, what is left reaches no ceiling:
/// it is no wall.
#[test]
fn stacked_window_jambs_and_a_cabinet_on_their_line_are_no_wall() {
    for (seed, draw) in [(17, 1), (59, 2)] {
        let (input, truth) = realism_draw(seed, draw);
        let s = score(&fit(&input, Method::Default), &truth);
        let o = &s.overall;
        assert!(
            o.precision >= 0.999,
            "generated {seed}, draw {draw}: precision {:.3}",
            o.precision
        );
    }
}

/// Generated 46's blinds in two windows join on one line across the pier
/// between them, a line pulled 3° off the facade by what is not planar
/// there. Each blind's planar part is fitted again on its own: parallel
/// to the facade, a fill of its opening, which the plan leaves out.
#[test]
fn blinds_joined_across_a_pier_are_each_fitted_on_their_own_and_left_out() {
    let (input, truth) = small_scan(generated_as_written(46), 1);
    assert_every_wall_and_no_other(
        "generated 46",
        &score(&fit(&input, Method::Default), &truth),
    );
}

/// A tree by the facade's end stands 2.6 to 3.4 m in front of it and
/// reaches past its end (generated 34 and 46, realism draw 1: 1 319 and
/// 342 inliers). Nothing of the building stands there: it is in front of
/// the building, as what stands within the facade's length is.
#[test]
fn a_tree_by_the_facades_end_is_in_front_of_the_building() {
    for seed in [34, 46] {
        let (input, truth) = realism_draw(seed, 1);
        let s = score(&fit(&input, Method::Default), &truth);
        assert_every_wall_and_no_other(&format!("generated {seed}"), &s);
    }
}

/// Generated 27 with its setups 12 m farther from the first facade. Its
/// back wall is seen through the windows on the lower stories, and on the
/// top story a plane 15 cm in front of it. A short piece of that plane lies
/// within the noise of a line to the back wall, tilted half a degree.
/// Joined pair by pair, the two planes became one wall off both; each
/// face is found on its own, on every story.
#[test]
fn two_parallel_planes_15_cm_apart_are_two_walls_however_their_pieces_chain() {
    let mut b = generated_as_written(27);
    let (a, e) = (b.footprint[0], b.footprint[1]);
    let length = (e[0] - a[0]).hypot(e[1] - a[1]);
    let out = [(e[1] - a[1]) / length, -(e[0] - a[0]) / length];
    for s in &mut b.setups {
        let side = (s.position[0] - a[0]) * out[0] + (s.position[1] - a[1]) * out[1];
        let k = 12.0_f64.copysign(side);
        s.position = [
            s.position[0] + k * out[0],
            s.position[1] + k * out[1],
            s.position[2],
        ];
    }
    let (input, truth) = small_scan(b, 1);
    assert_every_wall_and_no_other(
        "generated 27, setups 12 m farther",
        &score(&fit(&input, Method::Default), &truth),
    );
}

/// Generated 77's upper stories have every window covered (blinds and
/// opaque panes): nothing inside them is seen, not even their ceilings,
/// with realism, and from inside the building has one story. Its
/// facade's rows of windows tell all three, each ceiling inferred.
#[test]
fn stories_whose_windows_are_all_covered_are_told_by_the_facades_rows_of_windows() {
    for realism in [false, true] {
        let b = Building::generated(77);
        let b = if realism { realistic(b, 13.7) } else { b };
        let (input, truth) = small_scan(b, 1);
        let s = score(&fit(&input, Method::Default), &truth);
        assert_eq!(
            (s.plan_stories, s.truth_stories),
            (3, 3),
            "realism {realism}"
        );
        assert!(s.overall.recall >= 0.95, "recall {:.3}", s.overall.recall);
        assert_complete_and_honest("generated 77", &s);
    }
}

/// Generated 5 and 104 each have an interior door that the beams reach
/// only through a window, at a slant: one or two scanner columns, or a
/// patch under 30 cm wide, up a partition. It is an opening, a door.
#[test]
fn interior_doors_seen_through_a_slit_are_openings() {
    for seed in [5, 104] {
        for realism in [false, true] {
            let b = Building::generated(seed);
            let b = if realism { realistic(b, 13.7) } else { b };
            let (input, truth) = small_scan(b, 1);
            let s = score(&fit(&input, Method::Default), &truth);
            let o = &s.openings;
            let case = format!("generated {seed}, realism {realism}");
            assert!(o.recall >= 0.999, "{case}: recall {:.3}", o.recall);
            assert!(o.doors_matched >= 1, "{case}");
            assert_eq!(o.doors_as_door, o.doors_matched, "{case}");
            assert!(o.facade_precision >= 0.95, "{case}");
            assert_complete_and_honest(&case, &s);
        }
    }
}

/// The score lists every facade opening that matches no truth opening,
/// with its wall (protocol/score.md): one moved 10 m up a facade is one.
#[test]
fn the_score_names_each_extra_facade_opening_and_its_wall() {
    let (input, truth) = simulate_small("a_office");
    let mut plan = fit(&input, Method::Default);
    assert!(score(&plan, &truth).openings.facade_extra.is_empty());
    // The facade: the wall with the most windows.
    let w = plan
        .walls
        .iter_mut()
        .max_by_key(|w| w.openings.len())
        .unwrap();
    let mut moved = w.openings[0].clone();
    moved.z_min += 10.0;
    moved.z_max += 10.0;
    w.openings.push(moved.clone());
    let id = w.id;
    let o = score(&plan, &truth).openings;
    assert_eq!(o.facade_extra, vec![(id, moved)]);
    assert_eq!(o.facade_detected - o.facade_precise, 1);
}

/// Generated 18's partition is fitted up to its door's near jamb, and
/// generated 109's side wall, seen from inside, up to a window by the
/// corner: the beams through them cross the wall's line past its fitted
/// end, short of the wall that line runs into. They are openings, and
/// the wall runs over them. (Nothing under the window was seen, so the
/// plan cannot tell it from a door: its kind is not asserted.)
#[test]
fn openings_just_past_a_walls_fitted_end_are_found() {
    for (seed, realism) in [(18, false), (109, false), (109, true)] {
        let b = Building::generated(seed);
        let b = if realism { realistic(b, 13.7) } else { b };
        let (input, truth) = small_scan(b, 1);
        let s = score(&fit(&input, Method::Default), &truth);
        let (o, w) = (&s.openings, &s.overall);
        let case = format!("generated {seed}, realism {realism}");
        assert!(o.recall >= 0.999, "{case}: recall {:.3}", o.recall);
        assert!(o.facade_precision >= 0.95, "{case}");
        assert_eq!(o.doors_as_door, o.doors_matched, "{case}");
        assert!(w.recall >= 0.98 && w.precision >= 0.98, "{case}: walls");
    }
}

/// An exterior wall scanned from the street shows no other face, but
/// the beams through its windows hit their jambs, sills and heads, which
/// run back to it: its thickness is measured there. Generated 6 has
/// windows with blinds and opaque panes, which end their reveals short
/// or long; generated 73 a 41 cm wall, thicker than the 30 cm default.
#[test]
fn an_exterior_walls_thickness_is_measured_from_its_windows_reveals() {
    for (seed, realism) in [(6, false), (6, true), (73, false), (73, true)] {
        let b = Building::generated(seed);
        let b = if realism { realistic(b, 13.7) } else { b };
        let (input, truth) = small_scan(b, 1);
        let plan = fit(&input, Method::Default);
        let t = score(&plan, &truth).thickness;
        let case = format!("generated {seed}, realism {realism}: {t:?}");
        assert!(t.measured >= 2, "{case}");
        assert!(t.max_error_cm.is_some_and(|e| e <= 2.0), "{case}");
        let revealed = plan
            .walls
            .iter()
            .filter_map(|w| w.thickness)
            .filter(|t| t.source == ThicknessSource::Measured && t.other_face.is_none());
        assert!(revealed.count() >= 1, "{case}");
    }
}

/// The failure class of the second real room scan: from inside a room
/// with an opening, the wall with the opening is the room's side, not the
/// parallel wall behind it in the next room.
#[test]
fn inside_a_room_the_near_wall_is_found_not_the_one_seen_through_its_opening() {
    for realism in [false, true] {
        let b = building("h_room_inside");
        let b = if realism { realistic(b, 0.0) } else { b };
        let (input, _) = small_scan(b, 1);
        let plan = fit(&input, Method::Default);
        let st = &plan.stories[0];
        assert_eq!(st.floor_source, FloorSource::Seen);
        let height = st.ceiling_z - st.floor_z;
        assert!((height - 2.94).abs() <= 0.01, "height {height}");
        // The nearest wall in each direction from the scanner at (3.5, 2.4).
        let s = [3.5, 2.4];
        let nearest = |axis: usize, sign: f64| {
            plan.walls
                .iter()
                .filter(|w| {
                    let along = (w.start[1 - axis] - w.end[1 - axis]).abs();
                    let across = (w.start[axis] - w.end[axis]).abs();
                    let (lo, hi) = (
                        w.start[1 - axis].min(w.end[1 - axis]),
                        w.start[1 - axis].max(w.end[1 - axis]),
                    );
                    along > 1.0
                        && across < 0.1
                        && lo <= s[1 - axis] + 2.0
                        && hi >= s[1 - axis] - 2.0
                })
                .map(|w| (w.start[axis] + w.end[axis]) / 2.0)
                .filter(|x| (x - s[axis]) * sign > 0.0)
                .min_by(|a, b| (a - s[axis]).abs().total_cmp(&(b - s[axis]).abs()))
        };
        let spans = [
            nearest(0, -1.0),
            nearest(0, 1.0),
            nearest(1, -1.0),
            nearest(1, 1.0),
        ];
        let truth = [0.3, 8.025, 0.3, 4.9];
        // Within 2 cm; 3 cm when the walls bow by 1.5 cm and lean (the
        // truth is the plane they bow from).
        let tolerance = if realism { 0.03 } else { 0.02 };
        for (got, want) in spans.iter().zip(truth) {
            let got = got.unwrap_or(f64::NAN);
            assert!(
                (got - want).abs() <= tolerance,
                "realism {realism}: spans {spans:?}, want {truth:?}"
            );
        }
    }
}

/// A raised ground floor behind a street facade, a partition at x = 4.06
/// seen through the windows, and a car at the kerb whose end stands in
/// line with the partition.
const CAR_IN_LINE: &str = r#"
name = "car end in line with a partition"
footprint = [[0.0, 0.0], [12.0, 0.0], [12.0, 8.0], [0.0, 8.0]]
exterior_thickness = 0.3
[variants]
small = 300000
[[stories]]
floor = 0.5
ceiling = 3.3
[ground]
z = 0.0
margin = 20.0
[[windows]]
wall = 0
stories = [0]
from = 1.0
to = 3.0
sill = 0.9
head = 2.3
kind = "glass"
repeat = { count = 4, spacing = 2.9 }
[[interior_walls]]
stories = [0]
start = [4.06, 0.3]
end = [4.06, 7.7]
[[cars]]
position = [1.81, -3.0]
[[setups]]
position = [7.0, -12.0, 1.6]
heading = 90.0
h_fov = [-60.0, 60.0]
v_fov = [-25.0, 55.0]
"#;

#[test]
fn a_cars_end_in_line_with_a_partition_is_neither_wall_nor_floor() {
    let b = Building::parse(CAR_IN_LINE, "car").unwrap();
    let (input, truth) = small_scan(b, 1);
    let plan = fit(&input, Method::Default);
    // The partition ends at the facade; nothing runs out in front of it.
    for w in &plan.walls {
        assert!(w.start[1].min(w.end[1]) > -0.1, "{w:?}");
    }
    let s = score(&plan, &truth);
    assert_eq!(s.overall.precision, 1.0);
    // The ground between the car and the facade is not a floor.
    let st = &plan.stories[0];
    assert!(
        st.floor_range[0] <= 0.5 && st.floor_range[1] >= 0.5,
        "{:?}",
        st.floor_range
    );
}

#[test]
fn the_default_method_beats_the_paper_as_written() {
    for name in ["a_office", "c_four_sides", "f_raw_street"] {
        let (_, d) = scored(name, Method::Default);
        let (paper_plan, p) = scored(name, Method::Paper);
        eprintln!(
            "{name}: paper recall {:.3} precision {:.3}; default {:.3} {:.3}",
            p.overall.recall, p.overall.precision, d.overall.recall, d.overall.precision
        );
        assert_eq!(paper_plan.method, "paper");
        assert!(
            d.overall.recall >= p.overall.recall && d.overall.precision > p.overall.precision,
            "{name}"
        );
        assert!(
            d.overall.median_angle_deg.unwrap()
                < p.overall.median_angle_deg.unwrap_or(f64::INFINITY).max(0.5)
        );
    }
}

#[test]
fn a_scan_in_projected_coordinates_fits_as_it_does_near_the_origin() {
    // A UTM-like easting and northing: positions along a line are
    // measured from the origin, so far from it every turn of a refit
    // must keep to the same stretch of wall.
    const AT: [f64; 3] = [500_000.0, 5_000_000.0, 0.0];
    let (input, _) = simulate_small("d_rotated");
    let moved = |p: &[f64; 3]| [p[0] + AT[0], p[1] + AT[1], p[2] + AT[2]];
    let far = FitInput {
        points: input.points.iter().map(moved).collect(),
        setup_of: input.setup_of.clone(),
        setups: input.setups.iter().map(moved).collect(),
    };
    let (near, far) = (fit(&input, Method::Default), fit(&far, Method::Default));
    assert_eq!(near.stories.len(), far.stories.len());
    assert_eq!(near.walls.len(), far.walls.len());
    for (a, b) in near.walls.iter().zip(&far.walls) {
        for (p, q) in [(a.start, b.start), (a.end, b.end)] {
            let d = (q[0] - AT[0] - p[0]).hypot(q[1] - AT[1] - p[1]);
            assert!(d < 0.01, "{:?} and {:?} {d} m apart", a.start, b.start);
        }
    }
    assert_eq!(near.rooms.len(), far.rooms.len());
}

#[test]
fn fitting_is_deterministic_and_independent_of_point_order() {
    let (input, _) = simulate_small("d_rotated");
    let a = fit(&input, Method::Default);
    let b = fit(&input, Method::Default);
    assert_eq!(a, b);
    // The same points in another order (a fixed stride permutation).
    let n = input.points.len();
    let stride = 7919;
    let order: Vec<usize> = (0..n).map(|i| (i * stride) % n).collect();
    // A permutation because the stride is a prime that does not divide n.
    assert!(n % stride != 0);
    let shuffled = FitInput {
        points: order.iter().map(|&i| input.points[i]).collect(),
        setup_of: order.iter().map(|&i| input.setup_of[i]).collect(),
        setups: input.setups.clone(),
    };
    let c = fit(&shuffled, Method::Default);
    assert_eq!(a.stories.len(), c.stories.len());
    assert_eq!(a.walls.len(), c.walls.len());
    for (w, v) in a.walls.iter().zip(&c.walls) {
        for k in 0..2 {
            assert!(
                (w.start[k] - v.start[k]).abs() < 1e-3 && (w.end[k] - v.end[k]).abs() < 1e-3,
                "{w:?} vs {v:?}"
            );
        }
        assert_eq!(w.stories, v.stories);
    }
    // The paper's method is reproducible for its seed.
    assert_eq!(fit(&input, Method::Paper), fit(&input, Method::Paper));
}

#[test]
fn room_scan1_has_its_four_walls_floor_and_ceiling() {
    let (scan, _): (Scan, _) = io::read_scan(&fixture("real/room_scan1.pcd"), None).unwrap();
    let mut input = FitInput::default();
    input.push_scan(&scan);
    let plan = fit(&input, Method::Default);
    assert_eq!(plan.stories.len(), 1);
    let st = &plan.stories[0];
    assert_eq!(
        st.floor_source,
        FloorSource::Seen,
        "the floor is seen from inside"
    );
    let height = st.ceiling_z - st.floor_z;
    // 2.94 m floor to ceiling (fixtures/real/README.md), within 1 cm.
    assert!((height - 2.94).abs() <= 0.01, "height {height}");
    // Walls near x = -2.7 and 8.1, y = -1.5 and 3.04.
    let near = |axis: usize, at: f64| {
        plan.walls.iter().any(|w| {
            let along_other = (w.start[1 - axis] - w.end[1 - axis]).abs();
            (w.start[axis] - at).abs() < 0.25
                && (w.end[axis] - at).abs() < 0.25
                && along_other > 1.0
        })
    };
    assert!(
        near(0, -2.7) && near(0, 8.1) && near(1, -1.5) && near(1, 3.04),
        "{:#?}",
        plan.walls
    );
}

/// room_scan1's points and scanner turned about the scanner by `degrees`
/// and moved by `shift`.
fn room_scan1_turned(degrees: f64, shift: [f64; 3]) -> FitInput {
    let (scan, _): (Scan, _) = io::read_scan(&fixture("real/room_scan1.pcd"), None).unwrap();
    let mut input = FitInput::default();
    input.push_scan(&scan);
    let (s, c) = degrees.to_radians().sin_cos();
    let moved = |p: [f64; 3]| {
        [
            c * p[0] - s * p[1] + shift[0],
            s * p[0] + c * p[1] + shift[1],
            p[2] + shift[2],
        ]
    };
    input.points.iter_mut().for_each(|p| *p = moved(*p));
    input.setups.iter_mut().for_each(|p| *p = moved(*p));
    input
}

#[test]
fn room_scan1_turned_and_moved_keeps_its_height_and_its_room() {
    // The judging set's second scan of this room is turned; the floor is
    // not quite level (0.7°), and which stretch of it weighs most must
    // not move with the turn: 2.94 m within 1 cm. The room holding the
    // scanner closes at the y = 3.08 m wall, whose window recess 12 cm
    // deep, and the cabinets before the y = -1.48 m wall, share the
    // walls' bands: the face lines keep to the faces, and the room's
    // width across them (4.59 to 4.62 m) to 3 cm. At 5° the walls run
    // on to their far stretches, seen only above the furniture, that no
    // Hough line proposes; at 0° the room is not cut on the line through
    // the scanner, which no beam can cross. (At 118.4° a diagonal through
    // clutter, run on 9 m, lets the room leak: README, Accuracy.)
    let shift = [3.0, -2.0, 0.5];
    for degrees in [0.0, 5.0, 13.7, 33.1, 39.7, 45.0, 61.7, 90.0, 200.3, 301.9] {
        let plan = fit(&room_scan1_turned(degrees, shift), Method::Default);
        let st = &plan.stories[0];
        let height = st.ceiling_z - st.floor_z;
        assert!((height - 2.94).abs() <= 0.01, "{degrees}°: height {height}");
        let room = plan
            .rooms
            .iter()
            .find(|r| point_in_polygon([shift[0], shift[1]], &r.polygon));
        let Some(room) = room else {
            panic!("{degrees}°: no room holds the scanner");
        };
        // The polygon's extent in the scan's own frame.
        let (s, c) = degrees.to_radians().sin_cos();
        let back = |p: &[f64; 2]| {
            let (x, y) = (p[0] - shift[0], p[1] - shift[1]);
            [c * x + s * y, -s * x + c * y]
        };
        let extent = |k: usize| {
            let v = room.polygon.iter().map(|p| back(p)[k]);
            v.clone().fold(f64::NEG_INFINITY, f64::max) - v.fold(f64::INFINITY, f64::min)
        };
        let (long, across) = (extent(0), extent(1));
        assert!(
            (10.6..10.73).contains(&long),
            "{degrees}°: {long:.3} m long"
        );
        assert!(
            (4.58..4.63).contains(&across),
            "{degrees}°: {across:.3} m across"
        );
        assert!(
            (47.0..49.0).contains(&room.area),
            "{degrees}°: {} m²",
            room.area
        );
    }
}

/// The plan of `scan` (`fit` run on it), and what `fit` said on stderr.
fn fitted(scan: &std::path::Path, dir: &std::path::Path) -> (Plan, String) {
    let plan = dir.join("plan.json");
    let out = fenestra(&["fit", path_str(scan), "-o", path_str(&plan)]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let plan: Plan = serde_json::from_slice(&std::fs::read(&plan).unwrap()).unwrap();
    (plan, stderr(&out))
}

/// Simulates `building` into `scan` (its format by extension), with its
/// truth where asked.
fn simulated(
    building: &str,
    scan: &std::path::Path,
    points: &str,
    truth: Option<&std::path::Path>,
) {
    let building = fixture(building);
    let mut args = vec!["simulate", path_str(&building), "--points", points, "-q"];
    args.extend(["-o", path_str(scan)]);
    if let Some(t) = truth {
        args.extend(["--truth", path_str(t)]);
    }
    let out = fenestra(&args);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
}

/// `building` simulated at 200 000 points as PLY (with its truth) and as
/// PTX in `dir`: the PLY's path, the truth's, the PLY's plan with what
/// `fit` said of it, and the PTX's plan.
fn as_ply_and_ptx(
    building: &str,
    dir: &std::path::Path,
) -> (std::path::PathBuf, std::path::PathBuf, (Plan, String), Plan) {
    let (ply, ptx, truth) = (dir.join("s.ply"), dir.join("s.ptx"), dir.join("truth.json"));
    let model = format!("buildings/{building}.toml");
    simulated(&model, &ply, "200000", Some(&truth));
    simulated(&model, &ptx, "200000", None);
    let from_ply = fitted(&ply, dir);
    let (from_ptx, _) = fitted(&ptx, dir);
    (ply, truth, from_ply, from_ptx)
}

/// Where the truth's setups stood.
fn stood(truth: &std::path::Path) -> Vec<[f64; 3]> {
    let truth: serde_json::Value = serde_json::from_slice(&std::fs::read(truth).unwrap()).unwrap();
    let setups = truth["setups"].as_array().unwrap();
    setups
        .iter()
        .map(|s| std::array::from_fn(|k| s["position"][k].as_f64().unwrap()))
        .collect()
}

/// A street scan written as PLY records no scanner: `fit` tells where it
/// stood from the order of its points (a scanner's columns), says so, and
/// finds the walls it finds in the PTX of the same scan. The same points
/// in another order (sorted along x) tell it by the ground's returns
/// instead. The real room scan, in its sensor's frame, stood at the
/// origin, and its order says so.
#[test]
fn a_scan_that_records_no_scanner_is_fitted_from_where_its_points_say_it_stood() {
    let dir = tempfile::tempdir().unwrap();
    let (ply, truth, (from_ply, said), from_ptx) = as_ply_and_ptx("f_raw_street", dir.path());
    assert!(
        said.contains("told by the order of its points: 1 setup(s) at ("),
        "{said}"
    );
    let stood = stood(&truth)[0];
    let at = from_ply.setups[0].position;
    let off = (0..3).map(|k| (at[k] - stood[k]).abs()).fold(0.0, f64::max);
    assert!(off < 0.02, "told {at:?}, stood at {stood:?}");
    assert_eq!(from_ply.setups[0].position_from, PositionFrom::ScanOrder);
    assert_eq!(from_ptx.setups[0].position_from, PositionFrom::Recorded);
    assert_eq!(from_ply.walls.len(), from_ptx.walls.len());
    assert_eq!(from_ply.stories.len(), from_ptx.stories.len());
    // Sorted along x: no order of a scanner's, the ground's falloff tells.
    let xyz = dir.path().join("s.xyz");
    let out = fenestra(&["convert", path_str(&ply), path_str(&xyz), "-q"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = std::fs::read_to_string(&xyz).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    let x = |l: &str| l.split_whitespace().next().unwrap().parse::<f64>().unwrap();
    lines.sort_by(|a, b| x(a).total_cmp(&x(b)));
    std::fs::write(&xyz, lines.join("\n")).unwrap();
    let (sorted, said) = fitted(&xyz, dir.path());
    assert!(
        said.contains("estimated from the ground's returns at ("),
        "{said}"
    );
    let at = sorted.setups[0].position;
    assert!(
        (at[0] - stood[0]).hypot(at[1] - stood[1]) < 1.0,
        "estimated {at:?}"
    );
    assert_eq!(sorted.setups[0].position_from, PositionFrom::GroundFalloff);
    assert_eq!(sorted.walls.len(), from_ptx.walls.len());
    let (room, said) = fitted(&fixture("real/room_scan1.pcd"), dir.path());
    assert!(
        said.contains("told by the order of its points: 1 setup(s)"),
        "{said}"
    );
    let at = room.setups[0].position;
    assert!(at.iter().all(|v| v.abs() < 0.01), "{at:?}");
}

/// Four setups merged into one PLY, one after another, as exports write
/// them: each is told apart where its points begin, where it stood, and
/// the plan is the one of the PTX that records them.
#[test]
fn setups_merged_into_a_file_without_poses_are_told_apart_by_their_order() {
    let dir = tempfile::tempdir().unwrap();
    let (ply, truth, (from_ply, said), from_ptx) = as_ply_and_ptx("c_four_sides", dir.path());
    assert!(
        said.contains("told by the order of its points: 4 setup(s)"),
        "{said}"
    );
    let stood = stood(&truth);
    assert_eq!(from_ply.setups.len(), stood.len());
    for (told, stood) in from_ply.setups.iter().zip(&stood) {
        let off = (0..3)
            .map(|k| (told.position[k] - stood[k]).abs())
            .fold(0.0, f64::max);
        assert!(off < 0.02, "told {:?}, stood at {stood:?}", told.position);
    }
    assert_eq!(from_ply.walls.len(), from_ptx.walls.len());
    assert_eq!(from_ply.rooms.len(), from_ptx.rooms.len());
    assert_eq!(from_ply.stories.len(), from_ptx.stories.len());
    // Written again as E57, every setup's pose the identity and its points
    // placed already (as an export with the transforms applied): the
    // order tells the same setups.
    let e57 = dir.path().join("s.e57");
    let out = fenestra(&["convert", path_str(&ply), path_str(&e57), "-q"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let (from_e57, said) = fitted(&e57, dir.path());
    assert!(said.contains("records every setup at the origin"), "{said}");
    assert_eq!(from_e57.setups, from_ply.setups);
    assert_eq!(from_e57.walls.len(), from_ptx.walls.len());
}

#[test]
fn fit_cli_writes_every_plan_format() {
    let dir = tempfile::tempdir().unwrap();
    let scan = dir.path().join("b.ptx");
    let out = fenestra(&[
        "simulate",
        path_str(&fixture("buildings/b_hallway.toml")),
        "--out",
        path_str(&scan),
        "--points",
        "40000",
        "-q",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    for ext in ["json", "png", "svg", "geojson", "dxf"] {
        let path = dir.path().join(format!("plan.{ext}"));
        let out = fenestra(&["fit", path_str(&scan), "-o", path_str(&path)]);
        assert_eq!(out.status.code(), Some(0), "{ext}: {}", stderr(&out));
        assert!(std::fs::metadata(&path).unwrap().len() > 100, "{ext}");
    }
    let plan: Plan =
        serde_json::from_slice(&std::fs::read(dir.path().join("plan.json")).unwrap()).unwrap();
    assert_eq!(plan.method, "default");
    let svg = std::fs::read_to_string(dir.path().join("plan.svg")).unwrap();
    assert_eq!(svg.matches("class=\"wall\"").count(), plan.walls.len());
    // Stretches no beam reached are drawn as such.
    let unseen: usize = plan.walls.iter().map(|w| w.unseen.len()).sum();
    assert_eq!(svg.matches("class=\"unseen\"").count(), unseen);
    assert!(svg.contains("class=\"setup\"") && svg.contains("class=\"scale\""));
    // Walls run on past their fitted ends as the rooms take them, apart.
    assert!(svg.contains("class=\"inferred\""));
    // Rooms filled, each with its area as a label.
    assert!(!plan.rooms.is_empty());
    assert_eq!(svg.matches("class=\"room\"").count(), plan.rooms.len());
    for r in &plan.rooms {
        assert!(
            svg.contains(&format!(">{:.1} m²</text>", r.area)),
            "{}",
            r.area
        );
    }
    let geo: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("plan.geojson")).unwrap()).unwrap();
    let features = geo["features"].as_array().unwrap();
    let of_kind = |kind: &'static str| {
        features
            .iter()
            .filter(move |f| f["properties"]["kind"] == kind)
    };
    assert_eq!(of_kind("wall").count(), plan.walls.len());
    // Rooms as closed Polygons with their areas.
    assert_eq!(of_kind("room").count(), plan.rooms.len());
    for (f, r) in of_kind("room").zip(&plan.rooms) {
        let ring = f["geometry"]["coordinates"][0].as_array().unwrap();
        assert_eq!(
            (f["geometry"]["type"].as_str(), ring.len()),
            (Some("Polygon"), r.polygon.len() + 1)
        );
        assert_eq!(ring.first(), ring.last());
        assert_eq!(f["properties"]["area"].as_f64(), Some(r.area));
        assert_eq!(f["properties"]["story"].as_u64(), Some(r.story as u64));
    }
    let dxf = std::fs::read_to_string(dir.path().join("plan.dxf")).unwrap();
    let entities = |kind: &str| {
        dxf.matches(&format!("\n{kind}\r\n")).count() + dxf.matches(&format!("\n{kind}\n")).count()
    };
    assert_eq!(
        entities("LINE"),
        plan.walls.len() + plan.walls.iter().map(|w| w.openings.len()).sum::<usize>()
    );
    // Rooms on rooms-N: one closed polyline and one area text each.
    assert_eq!(entities("LWPOLYLINE"), plan.rooms.len());
    assert_eq!(entities("TEXT"), plan.rooms.len());
    assert!(dxf.contains("rooms-0"));
    // Without -o: JSON on stdout; the paper's method on request.
    let out = fenestra(&["fit", "--method", "paper", path_str(&scan)]);
    let paper: Plan = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(paper.method, "paper");
    let out = fenestra(&[
        "fit",
        path_str(&scan),
        "-o",
        path_str(&dir.path().join("plan.txt")),
    ]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn score_cli_prints_the_table() {
    let dir = tempfile::tempdir().unwrap();
    let (scan, truth, plan) = (
        dir.path().join("e.ptx"),
        dir.path().join("e.json"),
        dir.path().join("plan.json"),
    );
    let b = fixture("buildings/e_obstructed.toml");
    let out = fenestra(&[
        "simulate",
        path_str(&b),
        "--out",
        path_str(&scan),
        "--truth",
        path_str(&truth),
        "--points",
        "60000",
        "-q",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(
        fenestra(&["fit", path_str(&scan), "-o", path_str(&plan)])
            .status
            .code(),
        Some(0)
    );
    let out = fenestra(&["score", path_str(&plan), path_str(&truth)]);
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("stories: truth 2, plan 2"), "{text}");
    assert!(text.lines().any(|l| l.starts_with("all")), "{text}");
    let out = fenestra(&["score", "--json", path_str(&plan), path_str(&truth)]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["truth_stories"], 2);
}

/// A small checker for the subset of JSON Schema that
/// protocol/plan.schema.json uses: types, required fields, enums, array
/// items and lengths.
fn conforms(value: &serde_json::Value, schema: &serde_json::Value, at: &str) -> Result<(), String> {
    use serde_json::Value;
    if let Some(options) = schema.get("enum").and_then(Value::as_array)
        && !options.contains(value)
    {
        return Err(format!("{at}: {value} not in {options:?}"));
    }
    let types: Vec<&str> = match schema.get("type") {
        Some(Value::String(t)) => vec![t.as_str()],
        Some(Value::Array(ts)) => ts.iter().filter_map(Value::as_str).collect(),
        _ => Vec::new(),
    };
    let type_ok = types.is_empty()
        || types.iter().any(|t| match *t {
            "object" => value.is_object(),
            "array" => value.is_array(),
            "number" => value.is_number(),
            "integer" => value.is_u64() || value.is_i64(),
            "null" => value.is_null(),
            "string" => value.is_string(),
            "boolean" => value.is_boolean(),
            _ => false,
        });
    if !type_ok {
        return Err(format!("{at}: {value} is not {types:?}"));
    }
    if let (Some(obj), Some(required)) = (
        value.as_object(),
        schema.get("required").and_then(Value::as_array),
    ) {
        for r in required.iter().filter_map(Value::as_str) {
            if !obj.contains_key(r) {
                return Err(format!("{at}: missing {r}"));
            }
        }
    }
    if let (Some(obj), Some(props)) = (
        value.as_object(),
        schema.get("properties").and_then(Value::as_object),
    ) {
        for (k, sub) in props {
            if let Some(v) = obj.get(k) {
                conforms(v, sub, &format!("{at}.{k}"))?;
            }
        }
    }
    if let Some(items) = value.as_array() {
        let len = items.len() as u64;
        if schema
            .get("minItems")
            .and_then(Value::as_u64)
            .is_some_and(|m| len < m)
            || schema
                .get("maxItems")
                .and_then(Value::as_u64)
                .is_some_and(|m| len > m)
        {
            return Err(format!("{at}: {len} items"));
        }
        if let Some(sub) = schema.get("items") {
            for (i, v) in items.iter().enumerate() {
                conforms(v, sub, &format!("{at}[{i}]"))?;
            }
        }
    }
    Ok(())
}

#[test]
fn plans_of_both_methods_conform_to_the_published_schema() {
    let schema: serde_json::Value = serde_json::from_slice(
        &std::fs::read(common::repo().join("protocol/plan.schema.json")).unwrap(),
    )
    .unwrap();
    let (input, _) = simulate_small("e_obstructed");
    for method in [Method::Default, Method::Paper] {
        let plan = serde_json::to_value(fit(&input, method)).unwrap();
        conforms(&plan, &schema, "plan").unwrap();
    }
    // The checker does reject what the schema forbids.
    let broken = serde_json::json!({ "method": "guess" });
    assert!(conforms(&broken, &schema, "plan").is_err());
}

#[test]
fn one_core_and_every_core_give_the_same_plan() {
    let dir = tempfile::tempdir().unwrap();
    let scan = dir.path().join("a.ptx");
    let out = fenestra(&[
        "simulate",
        path_str(&fixture("buildings/a_office.toml")),
        "--out",
        path_str(&scan),
        "--points",
        "150000",
        "--realism",
        "-q",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let plan_with = |threads: &str| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_fenestra"))
            .args(["fit", path_str(&scan)])
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
        out.stdout
    };
    let one = plan_with("1");
    assert!(one.len() > 1000);
    assert!(
        one == plan_with("3"),
        "plans differ between 1 and 3 threads"
    );
}
