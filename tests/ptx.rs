//! PTX blocks: scanner-local points mapped by each block's row-vector
//! matrix (translation on the last row), zero rows counted as missing.

mod common;

use common::fixture;
use fenestra::io;

/// `[x y z 1] * M`, written out independently of the library.
fn row_times(m: [[f64; 4]; 4], p: [f64; 3]) -> [f64; 3] {
    let v = [p[0], p[1], p[2], 1.0];
    let mut out = [0.0; 3];
    for (c, o) in out.iter_mut().enumerate() {
        *o = (0..4).map(|r| v[r] * m[r][c]).sum();
    }
    out
}

#[test]
fn two_rotated_and_translated_blocks_land_where_the_matrices_say() {
    let (scan, skipped) = io::read_scan(&fixture("scans/two_blocks.ptx"), None).unwrap();
    assert_eq!(scan.setups.len(), 2);
    assert_eq!(skipped.missing, 2, "the two zero rows of block 0");

    let m0 = [
        [0.0, 1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [10.0, 20.0, 1.0, 1.0],
    ];
    let c = 0.866025403784;
    let m1 = [
        [c, 0.5, 0.0, 0.0],
        [-0.5, c, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [-5.0, 3.0, 0.5, 1.0],
    ];
    let local0 = [
        [1.0, 2.0, 3.0],
        [4.0, -1.5, 0.5],
        [2.5, 0.0, -1.0],
        [-3.0, 7.0, 2.0],
    ];
    let local1 = [
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [2.0, 2.0, 2.0],
    ];
    for (setup, (m, locals)) in scan.setups.iter().zip([(m0, &local0), (m1, &local1)]) {
        assert_eq!(setup.points.len(), 4);
        for (p, l) in setup.points.iter().zip(locals.iter()) {
            let want = row_times(m, *l);
            let got = p.xyz();
            for i in 0..3 {
                assert!((got[i] - want[i]).abs() < 1e-9, "{got:?} vs {want:?}");
            }
        }
    }
    // Block 0: local (1, 2, 3) turned 90° about z, then moved: (8, 21, 4).
    let first = scan.setups[0].points[0];
    assert!(
        (first.x - 8.0).abs() < 1e-12
            && (first.y - 21.0).abs() < 1e-12
            && (first.z - 4.0).abs() < 1e-12
    );
    assert_eq!(first.rgb, Some([10, 20, 30]));
    assert_eq!(first.intensity, Some(0.25));
    assert_eq!(scan.setups[1].points[3].rgb, None);
    // The pose's translation is the scanner position.
    let t = scan.setups[1].setup.pose.translation;
    assert_eq!([t.x, t.y, t.z], [-5.0, 3.0, 0.5]);
}

/// A block's header with the given matrix rows, then `points` rows.
fn ptx_with_matrix(m: [[f64; 4]; 4], points: &[[f64; 3]]) -> String {
    let mut s = format!("{}\n1\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n", points.len());
    for row in m {
        s += &format!("{} {} {} {}\n", row[0], row[1], row[2], row[3]);
    }
    for p in points {
        s += &format!("{} {} {} 0.5\n", p[0], p[1], p[2]);
    }
    s
}

/// A matrix that scales (millimetres to metres, say) is applied as it
/// stands, as PDAL does; the setup's pose is its rigid part, and `info`
/// says what scale it found.
#[test]
fn a_matrix_that_scales_is_applied_as_it_stands() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("millimetres.ptx");
    let m = [
        [0.0, 0.001, 0.0, 0.0],
        [-0.001, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.002, 0.0],
        [10.0, 20.0, 1.0, 1.0],
    ];
    let locals = [[1000.0, 2000.0, 3000.0], [-500.0, 250.0, 100.0]];
    std::fs::write(&path, ptx_with_matrix(m, &locals)).unwrap();
    let (scan, _) = io::read_scan(&path, None).unwrap();
    let setup = &scan.setups[0];
    for (p, l) in setup.points.iter().zip(&locals) {
        let want = row_times(m, *l);
        let got = p.xyz();
        for i in 0..3 {
            assert!((got[i] - want[i]).abs() < 1e-9, "{got:?} vs {want:?}");
        }
    }
    let pose = &setup.setup.pose;
    assert!((pose.rotation.determinant() - 1.0).abs() < 1e-12);
    assert!(
        (pose.rotation.transpose() * pose.rotation - nalgebra::Matrix3::identity()).norm() < 1e-12
    );
    let t = pose.translation;
    assert_eq!([t.x, t.y, t.z], [10.0, 20.0, 1.0]);
    let scale = setup.setup.scale.expect("the scale is kept");
    for (s, want) in scale.iter().zip([0.001, 0.001, 0.002]) {
        assert!((s - want).abs() < 1e-12, "{scale:?}");
    }
    let out = common::fenestra(&["info", common::path_str(&path)]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}", common::stderr(&out));
    assert!(text.contains("scale 0.001000 0.001000 0.002000"), "{text}");
}

/// A matrix that places no point (singular) is refused, naming the block
/// and the line.
#[test]
fn a_singular_matrix_is_refused_naming_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("flat.ptx");
    let m = [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ];
    std::fs::write(&path, ptx_with_matrix(m, &[[1.0, 2.0, 3.0]])).unwrap();
    let e = io::read_scan(&path, None).unwrap_err().to_string();
    assert!(
        e.contains("line 10") && e.contains("PTX block 0 header: matrix: singular"),
        "{e}"
    );
}
