//! Fixtures and comparisons shared by the integration tests.
#![allow(dead_code)]

pub mod http;
pub mod plans;
pub mod process;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use fenestra::cloud::{Point, Pose, Scan, Setup, SetupPoints};
use nalgebra::{Rotation3, Vector3};

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn fixture(rel: &str) -> PathBuf {
    repo().join("fixtures").join(rel)
}

/// Two setups at survey-grid magnitudes with non-identity poses (one
/// tilted), points with intensity and colour.
pub fn two_setup_scan() -> Scan {
    let tilted = Rotation3::from_axis_angle(&Vector3::z_axis(), -2.0)
        * Rotation3::from_axis_angle(&Vector3::x_axis(), 0.05);
    let poses = [
        Pose::from_heading(30f64.to_radians(), [500_010.25, 5_000_020.5, 300.125]),
        Pose::new(
            *tilted.matrix(),
            Vector3::new(500_031.0, 5_000_002.75, 299.5),
        )
        .unwrap(),
    ];
    let mut scan = Scan::default();
    for (id, pose) in poses.iter().enumerate() {
        let points = (0..60)
            .map(|k| {
                let k = k as f64;
                let local = [
                    3.0 + 0.37 * k,
                    -4.0 + 0.141 * k * (id as f64 + 1.0),
                    0.5 + 0.05 * k,
                ];
                let [x, y, z] = pose.apply(local);
                Point {
                    x,
                    y,
                    z,
                    intensity: Some(((k + 1.0) / 64.0) as f32),
                    rgb: Some([
                        (4 * k as u32) as u8,
                        (255 - 3 * k as u32) as u8,
                        (17 + id as u32) as u8,
                    ]),
                }
            })
            .collect();
        scan.setups.push(SetupPoints {
            setup: Setup::new(id as u32, *pose),
            points,
        });
    }
    scan
}

pub fn assert_points_close(a: &[Point], b: &[Point], tol: f64, intensity_tol: f32, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: point count");
    for (i, (p, q)) in a.iter().zip(b).enumerate() {
        let d = ((p.x - q.x).powi(2) + (p.y - q.y).powi(2) + (p.z - q.z).powi(2)).sqrt();
        assert!(
            d <= tol,
            "{what}: point {i} moved {d:.3e} m: {p:?} vs {q:?}"
        );
        match (p.intensity, q.intensity) {
            (Some(x), Some(y)) => assert!(
                (x - y).abs() <= intensity_tol,
                "{what}: point {i} intensity {x} vs {y}"
            ),
            (x, y) => assert_eq!(
                x.is_some(),
                y.is_some(),
                "{what}: point {i} intensity presence"
            ),
        }
        assert_eq!(p.rgb, q.rgb, "{what}: point {i} colour");
    }
}

pub fn assert_pose_close(a: &Pose, b: &Pose, what: &str) {
    let dr = (a.rotation - b.rotation).abs().max();
    let dt = (a.translation - b.translation).abs().max();
    assert!(
        dr < 1e-8 && dt < 1e-6,
        "{what}: pose differs (rotation {dr:.2e}, translation {dt:.2e})"
    );
}

pub fn fenestra(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fenestra"))
        .args(args)
        .output()
        .expect("the fenestra binary runs")
}

pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

pub fn path_str(p: &Path) -> &str {
    p.to_str().expect("test paths are UTF-8")
}

/// The Python of the interop venv (`scripts/test` makes it, or
/// FENESTRA_PYTHON names one); `None` when FENESTRA_SKIP_INTEROP is set.
pub fn python() -> Option<PathBuf> {
    if std::env::var_os("FENESTRA_SKIP_INTEROP").is_some() {
        eprintln!("FENESTRA_SKIP_INTEROP is set: interop with third-party tools not checked");
        return None;
    }
    let py = std::env::var_os("FENESTRA_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo().join(".venv/bin/python"));
    assert!(
        py.exists(),
        "{} not found: run scripts/test (it creates the venv with pye57, laspy and geocompy), \
         or set FENESTRA_SKIP_INTEROP=1",
        py.display()
    );
    Some(py)
}
