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
