//! The simulator: closed-form geometry, determinism, ground-truth
//! consistency, and the PTX it writes read back through the foundation.

mod common;

use common::{fenestra, fixture, path_str, stderr};
use fenestra::building::{Building, SurfaceClass};
use fenestra::io;
use fenestra::simulate::{self, Label, Simulation, Truth};

/// A 10 × 10 m box, walls 0.3 m, one story 0..3 m; on the south wall a
/// glass window at 2..4 m and a window with blinds at 6..8 m, sills at 1 m.
const BOX: &str = r#"
name = "box"
footprint = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]
exterior_thickness = 0.3
[[stories]]
floor = 0.0
ceiling = 3.0
[[windows]]
wall = 0
stories = [0]
from = 2.0
to = 4.0
sill = 1.0
head = 2.0
kind = "glass"
[[windows]]
wall = 0
stories = [0]
from = 6.0
to = 8.0
sill = 1.0
head = 2.0
kind = "blinds"
[[setups]]
position = [3.0, -5.0, 1.5]
heading = 90.0
h_fov = [-40.0, 40.0]
v_fov = [-20.0, 50.0]
h_step = 0.5
v_step = 0.5
"#;

fn box_sim(seed: u64) -> Simulation {
    Simulation::new(Building::parse(BOX, "box").unwrap(), seed)
}

fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    [v[0] / n, v[1] / n, v[2] / n]
}

#[test]
fn a_ray_through_a_glass_window_hits_the_back_wall_where_geometry_says() {
    let sim = box_sim(1);
    // Straight north at window height: through the glass, across the room,
    // onto the inner face of the north wall at y = 10 - 0.3.
    let (t, s) = sim.cast([3.0, -5.0, 1.5], [0.0, 1.0, 0.0]).unwrap();
    assert!((t - 14.7).abs() < 1e-9, "{t}");
    assert_eq!(s.class, SurfaceClass::ExteriorInner);
    // Aimed up through the window to the ceiling: from (3, -5, 1.5) towards
    // (3, 5, 3) crosses y = 0 at z = 2.25 (above the head): it hits the facade.
    let (t, s) = sim.cast([3.0, -5.0, 1.5], unit([0.0, 10.0, 1.5])).unwrap();
    assert_eq!(s.class, SurfaceClass::Facade);
    assert!((t - (25.0f64 + 0.5625).sqrt()).abs() < 1e-9);
    // A gentler climb passes the window (z = 1.8 at y = 0) and meets the
    // ceiling at z = 3: y = 5 · (3 - 1.5) / 0.3 - 5 = 20 -> the north wall first.
    let d = unit([0.0, 5.0, 0.3]);
    let (t, s) = sim.cast([3.0, -5.0, 1.5], d).unwrap();
    assert_eq!(s.class, SurfaceClass::ExteriorInner);
    assert!((t * d[1] - 14.7).abs() < 1e-9);
}

#[test]
fn blinds_stop_the_beam_and_under_the_sill_is_facade() {
    let sim = box_sim(1);
    // Towards x = 7 (behind the blinds) level at z = 1.5.
    let d = unit([4.0, 5.0, 0.0]);
    let (t, s) = sim.cast([3.0, -5.0, 1.5], d).unwrap();
    assert_eq!(s.class, SurfaceClass::Blinds);
    // Blinds hang 4 cm inside the wall's inner face: y = 0.34.
    assert!((t * d[1] - 5.34).abs() < 1e-9, "{}", t * d[1]);
    // Under the glass window's sill (z = 0.5 at y = 0): the facade, at y = 0.
    let d = unit([0.0, 5.0, -1.0]);
    let (t, s) = sim.cast([3.0, -5.0, 1.5], d).unwrap();
    assert_eq!(s.class, SurfaceClass::Facade);
    assert!((t * d[1] - 5.0).abs() < 1e-9);
}

#[test]
fn same_seed_same_scan_other_seed_other_noise() {
    let a = simulate::to_scan(&box_sim(7).run());
    let b = simulate::to_scan(&box_sim(7).run());
    let c = simulate::to_scan(&box_sim(8).run());
    assert_eq!(a, b);
    assert_eq!(
        a.point_count(),
        c.point_count(),
        "geometry does not depend on the seed"
    );
    assert_ne!(a, c);
}

#[test]
fn every_return_is_attributed_once_and_unseen_walls_say_so() {
    let sim = box_sim(3);
    let sweeps = sim.run();
    let truth = Truth::of(&sim, &sweeps);
    assert_eq!(truth.returns.values().sum::<u64>(), truth.points);
    let on_faces: u64 = sweeps
        .iter()
        .flat_map(|s| s.returns())
        .filter(|r| matches!(r.label, Label::Surface(s) if sim.geometry.surfaces[s as usize].face.is_some()))
        .count() as u64;
    assert_eq!(truth.walls.iter().map(|w| w.returns).sum::<u64>(), on_faces);
    // The scanner faces the south facade; the other facades are out of sight.
    for w in &truth.walls {
        assert_eq!(w.seen, w.returns > 0);
    }
    let south = truth
        .walls
        .iter()
        .find(|w| w.face.start == [0.0, 0.0] && w.face.end == [10.0, 0.0])
        .unwrap();
    assert!(south.seen && south.returns > 1000);
    let north = truth
        .walls
        .iter()
        .find(|w| w.face.start == [10.0, 10.0])
        .unwrap();
    assert!(!north.seen, "the north facade is behind the building");
    assert!(truth.returns["blinds"] > 0 && truth.returns["exterior_inner"] > 0);
    assert_eq!(truth.returns["ground"], 0);
}

#[test]
fn range_noise_has_the_configured_sigma() {
    let sim = box_sim(11);
    let sweeps = sim.run();
    // Returns on the north wall's inner face (y = 9.7), at near-normal
    // incidence: their spread in y is the 3 mm range noise.
    let ys: Vec<f64> = simulate::to_scan(&sweeps)
        .points()
        .filter(|p| (p.y - 9.7).abs() < 0.05)
        .map(|p| p.y)
        .collect();
    assert!(ys.len() > 200, "{}", ys.len());
    let mean = ys.iter().sum::<f64>() / ys.len() as f64;
    let sd = (ys.iter().map(|y| (y - mean).powi(2)).sum::<f64>() / ys.len() as f64).sqrt();
    assert!((mean - 9.7).abs() < 0.001, "{mean}");
    assert!((0.0024..0.0034).contains(&sd), "{sd}");
}

#[test]
fn the_cli_writes_ptx_truth_and_preview_and_the_ptx_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let (ptx, truth, png) = (
        dir.path().join("c.ptx"),
        dir.path().join("c.json"),
        dir.path().join("c.png"),
    );
    let building = fixture("buildings/c_four_sides.toml");
    let out = fenestra(&[
        "simulate",
        path_str(&building),
        "--out",
        path_str(&ptx),
        "--truth",
        path_str(&truth),
        "--preview",
        path_str(&png),
        "--points",
        "40000",
        "--seed",
        "5",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let truth: Truth = serde_json::from_slice(&std::fs::read(&truth).unwrap()).unwrap();
    assert_eq!(truth.setups.len(), 4);
    assert_eq!(truth.stories.len(), 2);
    assert!((30_000..50_000).contains(&truth.points), "{}", truth.points);
    assert!(std::fs::metadata(&png).unwrap().len() > 1000);

    let (scan, skipped) = io::read_scan(&ptx, None).unwrap();
    assert_eq!(scan.point_count() as u64, truth.points);
    assert_eq!(scan.setups.len(), 4);
    let cells: usize = truth.setups.iter().map(|s| s.columns * s.rows).sum();
    assert_eq!(
        skipped.missing as usize + scan.point_count(),
        cells,
        "missing returns are zero rows"
    );

    // The same simulation in memory: the PTX holds those project-frame points.
    let mut sim = Simulation::new(Building::load(&building).unwrap(), 5);
    sim.set_step_scale(truth.step_scale);
    let expected = simulate::to_scan(&sim.run());
    for (a, b) in expected.setups.iter().zip(&scan.setups) {
        common::assert_pose_close(&a.setup.pose, &b.setup.pose, "recorded pose");
        common::assert_points_close(&a.points, &b.points, 2e-6, 1e-6, "PTX read back");
    }
    // Registration error: recorded poses are near, not at, the true ones.
    for s in &truth.setups {
        let d = (0..3)
            .map(|i| (s.position[i] - s.recorded_position[i]).abs())
            .fold(0.0, f64::max);
        assert!(d > 0.0 && d < 0.03, "{d}");
    }
}

#[test]
fn every_fixture_building_simulates_its_small_variant_in_range() {
    for entry in std::fs::read_dir(fixture("buildings")).unwrap() {
        let path = entry.unwrap().path();
        let building = Building::load(&path).unwrap();
        let small = building.variants["small"];
        let mut sim = Simulation::new(building, 1);
        sim.aim_for_points(small);
        let truth = Truth::of(&sim, &sim.run());
        let ratio = truth.points as f64 / small as f64;
        assert!(
            (0.9..1.1).contains(&ratio),
            "{}: {} points for {small}",
            path.display(),
            truth.points
        );
        assert!(
            truth.walls.iter().filter(|w| w.seen).count() >= 4,
            "{}",
            path.display()
        );
    }
}

#[test]
fn a_bad_building_file_names_the_field_or_line() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    let out_path = dir.path().join("x.ptx");
    for (from, to, expected) in [
        ("from = 6.0", "from = 9.9", "windows[1]"),
        ("ceiling = 3.0", "ceiling = \"high\"", "line 7"),
    ] {
        std::fs::write(&path, BOX.replace(from, to)).unwrap();
        let out = fenestra(&["simulate", path_str(&path), "--out", path_str(&out_path)]);
        assert_eq!(out.status.code(), Some(2));
        assert!(stderr(&out).contains(expected), "{}", stderr(&out));
    }
}

fn box_with(realism: &str, seed: u64) -> Simulation {
    let text = format!("{BOX}\n[realism]\n{realism}\n");
    Simulation::new(Building::parse(&text, "box").unwrap(), seed)
}

#[test]
fn glass_answers_and_mirrors_only_with_realism_and_stays_deterministic() {
    let clean = box_sim(5);
    let clean_truth = Truth::of(&clean, &clean.run());
    assert_eq!(clean_truth.returns["glass"], 0);
    let sim = box_with("glass_returns = 0.2\nghosts = 0.1", 5);
    let sweeps = sim.run();
    let truth = Truth::of(&sim, &sweeps);
    assert!(truth.returns["glass"] > 0, "{:?}", truth.returns);
    assert!(
        truth.returns["outlier"] > clean_truth.returns["outlier"],
        "mirror ghosts"
    );
    assert_eq!(truth.returns.values().sum::<u64>(), truth.points);
    // Glass returns lie on the pane, in the middle of the 0.3 m wall.
    for r in sweeps.iter().flat_map(|s| s.returns().map(move |r| (s, r))) {
        let (s, r) = r;
        if let Label::Surface(k) = r.label
            && sim.geometry.surfaces[k as usize].class == SurfaceClass::Glass
        {
            let p = s.setup.true_pose.apply(r.local);
            assert!((p[1] - 0.15).abs() < 0.05, "a glass return at {p:?}");
        }
    }
    assert_eq!(
        simulate::to_scan(&sweeps),
        simulate::to_scan(&box_with("glass_returns = 0.2\nghosts = 0.1", 5).run())
    );
}

#[test]
fn a_bowed_wall_strays_from_its_plane_by_the_bow() {
    let sim = box_with("bow = 0.05", 2);
    let sweeps = sim.run();
    let mut worst: f64 = 0.0;
    for s in &sweeps {
        for r in s.returns() {
            if let Label::Surface(k) = r.label
                && sim.geometry.surfaces[k as usize].class == SurfaceClass::Facade
            {
                let p = s.setup.true_pose.apply(r.local);
                // The south facade is y = 0, seen from y < 0.
                if p[2] > 0.1 && p[0] > 0.5 && p[0] < 9.5 {
                    worst = worst.max(p[1].abs());
                }
            }
        }
    }
    // 5 cm at mid-span plus 3 mm noise; flat, it would stay within 1.5 cm.
    assert!(worst > 0.04 && worst < 0.07, "strays {worst}");
}

#[test]
fn a_turned_building_turns_its_truth_and_its_scanners() {
    let b = Building::parse(BOX, "box").unwrap().rotated(30.0);
    let sim = Simulation::new(b, 1);
    let truth = Truth::of(&sim, &sim.run());
    let south = &truth.walls[0].face;
    let angle = (south.end[1] - south.start[1]).atan2(south.end[0] - south.start[0]);
    assert!((angle.to_degrees() - 30.0).abs() < 1e-9);
    let s = truth.setups[0].position;
    let (c, si) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
    assert!(
        (s[0] - (3.0 * c + 5.0 * si)).abs() < 1e-9 && (s[1] - (3.0 * si - 5.0 * c)).abs() < 1e-9
    );
    // The same returns as unturned: the scan turned with the building.
    let unturned = box_sim(1);
    assert_eq!(truth.points, Truth::of(&unturned, &unturned.run()).points);
}

#[test]
fn the_truth_counts_the_beams_through_each_opening() {
    let sim = box_sim(1);
    let truth = Truth::of(&sim, &sim.run());
    assert_eq!(truth.openings.len(), 2);
    let glass = &truth.openings[0];
    assert!(glass.opening.transmits && glass.beams > 100, "{glass:?}");
    assert_eq!((glass.opening.z_min, glass.opening.z_max), (1.0, 2.0));
}

#[test]
fn a_room_counts_the_returns_that_show_it_and_not_its_windows_reveals() {
    let sim = box_sim(1);
    let truth = Truth::of(&sim, &sim.run());
    let r = &truth.returns;
    assert!(r["reveal"] > 0, "{r:?}");
    // One room: everything inside the walls; the jambs, sills, heads and
    // blinds of its windows show the windows, not the room.
    assert_eq!(truth.rooms.len(), 1);
    assert_eq!(
        truth.rooms[0].returns,
        r["exterior_inner"] + r["ceiling"] + r["floor"] + r["clutter"],
        "{r:?}"
    );
}

#[test]
fn realism_out_of_range_names_the_field() {
    let text = format!("{BOX}\n[realism]\nmixed_pixels = 2.0\n");
    let err = Building::parse(&text, "box.toml").unwrap_err().to_string();
    assert!(
        err.contains("box.toml") && err.contains("realism.mixed_pixels"),
        "{err}"
    );
}

#[test]
fn a_generated_building_file_reads_back_as_the_same_building_and_simulates() {
    let dir = tempfile::tempdir().unwrap();
    let (model, ptx) = (dir.path().join("g.toml"), dir.path().join("g.ptx"));
    let out = fenestra(&["generate", "--seed", "5", "--out", path_str(&model)]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = std::fs::read_to_string(&model).unwrap();
    assert!(text.starts_with("# generated 5"), "{text}");
    let read = Building::load(&model).unwrap();
    let again = Building::generated(5);
    assert_eq!(read.footprint, again.footprint);
    assert_eq!(read.setups.len(), again.setups.len());
    let out = fenestra(&[
        "simulate",
        path_str(&model),
        "--out",
        path_str(&ptx),
        "--points",
        "20000",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let (scan, _) = io::read_scan(&ptx, None).unwrap();
    assert_eq!(scan.setups.len(), again.setups.len());
    assert!(scan.point_count() > 5_000, "{} points", scan.point_count());
}
