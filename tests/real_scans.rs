//! The measured scans in fixtures/real read with their published counts and
//! the extents their README describes.

mod common;

use common::fixture;
use fenestra::io;

#[test]
fn room_scan1_pcd_binary_compressed_reads_all_112586_points() {
    let (scan, skipped) = io::read_scan(&fixture("real/room_scan1.pcd"), None).unwrap();
    assert_eq!(scan.point_count(), 112_586);
    assert_eq!(skipped.total(), 0);
    let b = scan.bounding_box().unwrap();
    // Floor near z = -1.28 and ceiling near 1.66 (a few points stray beyond).
    assert!(b.min[2] > -1.5 && b.min[2] < -1.25, "{b:?}");
    assert!(b.max[2] > 1.6 && b.max[2] < 1.9, "{b:?}");
    // Most points lie between the walls at x = -2.7..8.1, y = -1.5..3.04.
    let inside = scan
        .points()
        .filter(|p| (-2.8..8.2).contains(&p.x) && (-1.6..3.15).contains(&p.y))
        .count();
    assert!(
        inside as f64 > 0.8 * 112_586.0,
        "{inside} points inside the room"
    );
}

#[test]
fn pump_e57_reads_all_155201_points_with_intensity_and_colour() {
    let (scan, skipped) =
        io::read_scan(&fixture("real/pumpAVisualReferenceImage.e57"), None).unwrap();
    assert_eq!(scan.point_count(), 155_201);
    assert_eq!(skipped.total(), 0);
    assert_eq!(scan.setups.len(), 1);
    assert_eq!(scan.setups[0].setup.name.as_deref(), Some("pumpA"));
    let b = scan.bounding_box().unwrap();
    let size = b.size();
    // A pump room a few metres across, about 3.7 m floor to ceiling.
    assert!(size.iter().all(|s| (2.0..10.0).contains(s)), "{size:?}");
    assert!(
        scan.points()
            .all(|p| p.intensity.is_some_and(|i| (0.0..=1.0).contains(&i)))
    );
    assert!(scan.has_rgb());
}
