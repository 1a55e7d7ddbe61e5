//! Every writable format written and read back, and every pair of formats
//! chained: same count, coordinates within 1 µm, intensity within the
//! target's quantisation, colours equal, poses kept where both ends carry
//! setups (PTX, E57).

mod common;

use common::{assert_points_close, assert_pose_close, two_setup_scan};
use fenestra::cloud::{Point, Scan};
use fenestra::io::{self, Format};

/// Coordinates travel within 1 µm: text formats print micrometres, LAS
/// quantises to 1 µm, binary formats store doubles.
const XYZ_TOL: f64 = 1e-6;

fn intensity_step(f: Format) -> f32 {
    match f {
        Format::Pts => 1.0 / 4095.0,
        Format::Las | Format::Laz => 1.0 / 65535.0,
        _ => 1e-6,
    }
}

fn ext(f: Format) -> &'static str {
    match f {
        Format::Ptx => "ptx",
        Format::Pts => "pts",
        Format::Xyz => "xyz",
        Format::Csv => "csv",
        Format::Ply | Format::PlyAscii => "ply",
        Format::Pcd | Format::PcdAscii | Format::PcdCompressed => "pcd",
        Format::Las => "las",
        Format::Laz => "laz",
        Format::E57 => "e57",
    }
}

fn through(dir: &std::path::Path, scan: &Scan, f: Format, tag: &str) -> Scan {
    let path = dir.join(format!("{tag}-{}.{}", f.name(), ext(f)));
    io::write_scan(&path, Some(f), scan).unwrap_or_else(|e| panic!("write {}: {e}", f.name()));
    // Reading goes by extension, as a user's file would.
    let (back, skipped) =
        io::read_scan(&path, None).unwrap_or_else(|e| panic!("read {}: {e}", f.name()));
    assert_eq!(skipped.total(), 0, "{}: nothing skipped", f.name());
    back
}

fn all_points(scan: &Scan) -> Vec<Point> {
    scan.points().copied().collect()
}

fn check(original: &Scan, back: &Scan, formats: &[Format], what: &str) {
    let tol_i = formats
        .iter()
        .map(|f| intensity_step(*f))
        .fold(0.0, f32::max);
    assert_points_close(
        &all_points(original),
        &all_points(back),
        XYZ_TOL * formats.len() as f64,
        tol_i,
        what,
    );
    if formats.iter().all(|f| f.carries_setups()) {
        assert_eq!(back.setups.len(), original.setups.len(), "{what}: setups");
        for (a, b) in original.setups.iter().zip(&back.setups) {
            assert_pose_close(&a.setup.pose, &b.setup.pose, what);
            assert_eq!(
                a.points.len(),
                b.points.len(),
                "{what}: points of setup {}",
                a.setup.id
            );
        }
    } else {
        assert_eq!(
            back.setups.len(),
            1,
            "{what}: a format without setups holds one"
        );
    }
}

#[test]
fn every_format_round_trips_the_two_setup_fixture() {
    let dir = tempfile::tempdir().unwrap();
    let scan = two_setup_scan();
    for f in Format::ALL {
        let back = through(dir.path(), &scan, f, "single");
        check(&scan, &back, &[f], f.name());
    }
}

#[test]
fn every_pair_of_formats_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    let scan = two_setup_scan();
    for a in Format::ALL {
        let mid = through(dir.path(), &scan, a, "first");
        for b in Format::ALL {
            let back = through(dir.path(), &mid, b, &format!("second-{}", a.name()));
            check(
                &scan,
                &back,
                &[a, b],
                &format!("{} -> {}", a.name(), b.name()),
            );
        }
    }
}

#[test]
fn single_setup_pose_survives_pcd_viewpoint() {
    let dir = tempfile::tempdir().unwrap();
    let mut scan = two_setup_scan();
    scan.setups.truncate(1);
    for f in [Format::Pcd, Format::PcdAscii, Format::PcdCompressed] {
        let back = through(dir.path(), &scan, f, "viewpoint");
        assert_pose_close(
            &scan.setups[0].setup.pose,
            &back.setups[0].setup.pose,
            f.name(),
        );
    }
}

#[test]
fn points_without_intensity_or_colour_stay_without() {
    let dir = tempfile::tempdir().unwrap();
    let mut scan = two_setup_scan();
    for s in &mut scan.setups {
        for p in &mut s.points {
            p.intensity = None;
            p.rgb = None;
        }
    }
    // LAS always stores an intensity, so it is left out here.
    for f in Format::ALL
        .into_iter()
        .filter(|f| !matches!(f, Format::Las | Format::Laz))
    {
        let back = through(dir.path(), &scan, f, "bare");
        assert!(
            back.points()
                .all(|p| p.intensity.is_none() && p.rgb.is_none()),
            "{}",
            f.name()
        );
    }
}
