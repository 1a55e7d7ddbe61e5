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
