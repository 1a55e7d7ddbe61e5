//! Interop with third-party implementations: files fenestra writes open in
//! pye57 (libE57Format) and laspy with the same points and poses, and files
//! they write open in fenestra with the same points. Needs the Python venv
//! that `scripts/test` creates (or FENESTRA_PYTHON); set
//! FENESTRA_SKIP_INTEROP=1 to run the rest of the suite without it.

mod common;

use std::path::Path;
use std::process::Command;

use common::{path_str, python, repo, two_setup_scan};
use fenestra::cloud::Pose;
use fenestra::io::{self, Format};
use serde_json::Value;

fn peer(py: &Path, verb: &str, file: &Path) -> Value {
    let out = Command::new(py)
        .arg(repo().join("tests/interop/peer.py"))
        .args([verb, path_str(file)])
        .output()
        .expect("python runs");
    assert!(
        out.status.success(),
        "peer.py {verb}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("peer prints JSON")
}

fn points_of(setup: &Value) -> Vec<[f64; 4]> {
    setup["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            let v: Vec<f64> = p
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            [v[0], v[1], v[2], v[3]]
        })
        .collect()
}

fn assert_same(
    ours: &[fenestra::cloud::Point],
    theirs: &[[f64; 4]],
    xyz_tol: f64,
    i_tol: f64,
    what: &str,
) {
    assert_eq!(ours.len(), theirs.len(), "{what}: count");
    for (k, (p, q)) in ours.iter().zip(theirs).enumerate() {
        let d = (p.x - q[0])
            .abs()
            .max((p.y - q[1]).abs())
            .max((p.z - q[2]).abs());
        assert!(d <= xyz_tol, "{what}: point {k} differs by {d:.2e} m");
        let i = f64::from(p.intensity.unwrap_or(-1.0));
        assert!(
            (i - q[3]).abs() <= i_tol,
            "{what}: point {k} intensity {i} vs {}",
            q[3]
        );
    }
}

fn pose_of(setup: &Value) -> Pose {
    let r: Vec<f64> = setup["rotation"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let t: Vec<f64> = setup["translation"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    Pose::from_quaternion(r[0], r[1], r[2], r[3], [t[0], t[1], t[2]])
}

#[test]
fn pye57_reads_our_e57_with_setups_poses_and_points() {
    let Some(py) = python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ours.e57");
    let scan = two_setup_scan();
    io::write_scan(&path, Some(Format::E57), &scan).unwrap();
    let theirs = peer(&py, "read", &path);
    let setups = theirs["setups"].as_array().unwrap();
    assert_eq!(setups.len(), 2);
    for (ours, t) in scan.setups.iter().zip(setups) {
        common::assert_pose_close(&ours.setup.pose, &pose_of(t), "pose via pye57");
        assert_same(
            &ours.points,
            &points_of(t),
            1e-6,
            1e-6,
            "pye57 reading ours",
        );
    }
}

#[test]
fn we_read_pye57_files_with_poses_and_skip_invalid_points() {
    let Some(py) = python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("theirs.e57");
    let truth = peer(&py, "write", &path);
    let (scan, skipped) = io::read_scan(&path, None).unwrap();
    assert_eq!(skipped.invalid, 2, "one invalid point per setup");
    let setups = truth["setups"].as_array().unwrap();
    assert_eq!(scan.setups.len(), setups.len());
    for (ours, t) in scan.setups.iter().zip(setups) {
        common::assert_pose_close(&ours.setup.pose, &pose_of(t), "pose written by pye57");
        assert_same(
            &ours.points,
            &points_of(t),
            1e-6,
            1e-6,
            "reading pye57's file",
        );
    }
}

#[test]
fn laspy_reads_our_las_and_laz() {
    let Some(py) = python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let scan = two_setup_scan();
    let ours: Vec<_> = scan.points().copied().collect();
    for f in [Format::Las, Format::Laz] {
        let path = dir.path().join(format!("ours.{}", f.name()));
        io::write_scan(&path, Some(f), &scan).unwrap();
        let theirs = peer(&py, "read", &path);
        assert_same(
            &ours,
            &points_of(&theirs["setups"][0]),
            1e-6,
            1.0 / 65535.0,
            f.name(),
        );
    }
}

#[test]
fn we_read_laspy_las_and_laz() {
    let Some(py) = python() else { return };
    let dir = tempfile::tempdir().unwrap();
    for ext in ["las", "laz"] {
        let path = dir.path().join(format!("theirs.{ext}"));
        let truth = peer(&py, "write", &path);
        let (scan, _) = io::read_scan(&path, None).unwrap();
        let ours: Vec<_> = scan.points().copied().collect();
        assert_same(&ours, &points_of(&truth["setups"][0]), 1e-9, 1e-6, ext);
    }
}

/// `fenestra fit` of the building's simulated scan, as the plan and as IFC
/// read by IfcOpenShell.
fn fitted_as_ifc(py: &Path, building: &str) -> (fenestra::fit::Plan, Value) {
    let dir = tempfile::tempdir().unwrap();
    let (scan, json, ifc) = (
        dir.path().join("scan.ptx"),
        dir.path().join("plan.json"),
        dir.path().join("plan.ifc"),
    );
    let building = common::fixture(&format!("buildings/{building}.toml"));
    let out = common::fenestra(&[
        "simulate",
        path_str(&building),
        "-o",
        path_str(&scan),
        "--points",
        "60000",
        "-q",
    ]);
    assert!(out.status.success(), "{}", common::stderr(&out));
    for plan in [&json, &ifc] {
        let out = common::fenestra(&["fit", path_str(&scan), "-o", path_str(plan)]);
        assert!(out.status.success(), "{}", common::stderr(&out));
    }
    let plan = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    (plan, peer(py, "ifc", &ifc))
}

fn count(v: &Value, key: &str) -> usize {
    v[key].as_array().map_or(0, Vec::len)
}

#[test]
fn ifcopenshell_reads_our_ifc_with_storeys_walls_openings_and_room_areas() {
    let Some(py) = python() else { return };
    let (plan, ifc) = fitted_as_ifc(&py, "a_office");
    assert_eq!(ifc["schema"], "IFC4");
    assert_eq!(ifc["problems"], serde_json::json!([]), "valid IFC4");
    // A storey per story, at its floor.
    assert_eq!(count(&ifc, "storeys"), plan.stories.len());
    for (s, st) in ifc["storeys"].as_array().unwrap().iter().zip(&plan.stories) {
        assert_eq!(s["name"], format!("Story {}", st.index));
        assert!((s["elevation"].as_f64().unwrap() - st.floor_z).abs() < 1e-9);
    }
    // No wall of this office is seen from both sides: an IfcWall per wall
    // and story, in that story's storey, with its thickness's source.
    assert!(
        plan.walls
            .iter()
            .all(|w| w.thickness.is_none_or(|t| t.other_face.is_none()))
    );
    let walls = ifc["walls"].as_array().unwrap();
    assert_eq!(
        walls.len(),
        plan.walls.iter().map(|w| w.stories.len()).sum::<usize>()
    );
    for w in walls {
        let source = &w["psets"]["Fenestra_Wall"]["ThicknessSource"];
        assert!(source == "measured" || source == "assumed", "{w}");
        assert!(w["storey"].as_str().unwrap().starts_with("Story "));
    }
    // Every opening voids its wall and holds a window or a door.
    let openings: Vec<_> = plan.walls.iter().flat_map(|w| &w.openings).collect();
    let windows = openings
        .iter()
        .filter(|o| o.kind == fenestra::fit::OpeningKind::Window)
        .count();
    assert_eq!(count(&ifc, "openings"), openings.len());
    assert_eq!(
        (ifc["windows"].as_u64(), ifc["doors"].as_u64()),
        (
            Some(windows as u64),
            Some((openings.len() - windows) as u64)
        )
    );
    for o in ifc["openings"].as_array().unwrap() {
        assert_eq!(o["fillings"].as_array().unwrap().len(), 1, "{o}");
    }
    let voided: u64 = walls.iter().map(|w| w["openings"].as_u64().unwrap()).sum();
    assert_eq!(voided as usize, openings.len());
    // A space per room, in its storey, whose area reads back as the plan's.
    assert!(!plan.rooms.is_empty());
    let spaces = ifc["spaces"].as_array().unwrap();
    assert_eq!(spaces.len(), plan.rooms.len());
    for r in &plan.rooms {
        let space = spaces
            .iter()
            .find(|s| s["name"] == format!("Room {}", r.id))
            .unwrap();
        assert_eq!(space["storey"], format!("Story {}", r.story));
        let area = space["psets"]["Qto_SpaceBaseQuantities"]["NetFloorArea"]
            .as_f64()
            .unwrap();
        assert!((area - r.area).abs() < 1e-9, "{area} vs {}", r.area);
    }
}

#[test]
fn a_wall_seen_from_both_sides_is_one_ifc_wall_as_thick_as_its_faces_are_apart() {
    let Some(py) = python() else { return };
    let (plan, ifc) = fitted_as_ifc(&py, "c_four_sides");
    assert_eq!(ifc["problems"], serde_json::json!([]), "valid IFC4");
    let faces_of = |id: u32| plan.walls.iter().find(|w| w.id == id);
    let other = |w: &fenestra::fit::PlanWall| {
        w.thickness
            .and_then(|t| t.other_face)
            .and_then(faces_of)
            .filter(|o| o.thickness.and_then(|t| t.other_face) == Some(w.id))
    };
    // Per story, a pair of faces sharing it is one wall.
    let paired: usize = plan
        .walls
        .iter()
        .filter_map(|w| Some((w, other(w)?)))
        .filter(|(w, o)| w.id < o.id)
        .map(|(w, o)| w.stories.iter().filter(|s| o.stories.contains(s)).count())
        .sum();
    assert!(paired >= 4, "the facades' inner faces are seen: {paired}");
    let walls = ifc["walls"].as_array().unwrap();
    assert_eq!(
        walls.len(),
        plan.walls.iter().map(|w| w.stories.len()).sum::<usize>() - paired
    );
    for w in walls
        .iter()
        .filter(|w| w["tag"].as_str().unwrap().contains('+'))
    {
        let set = &w["psets"]["Fenestra_Wall"];
        assert_eq!(set["ThicknessSource"], "measured");
        // The building's walls are 0.15 and 0.30 m thick.
        let t = set["Thickness"].as_f64().unwrap();
        assert!((t - 0.15).abs() < 0.03 || (t - 0.30).abs() < 0.03, "{w}");
    }
}
