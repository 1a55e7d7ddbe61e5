//! The scanner link against the fake scanner over real loopback TCP:
//! every point arrives exactly once through dropped frames, corrupted
//! bytes, garbage and forced disconnects.

use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Duration;

use fenestra::scanner::fake::{FakeConfig, FakeScanner, FakeSetup, Faults};
use fenestra::scanner::link::{self, LinkConfig, LinkCounters};
use fenestra::scanner::{FramePoint, Station};
use tokio::net::TcpListener;

/// Two setups of `per_setup` measurements each, as the instrument would
/// report them, and the project-frame checksum a receiver must reproduce.
fn setups(per_setup: usize) -> (Vec<FakeSetup>, f64) {
    let stations = [
        Station {
            e0: 500_010.0,
            n0: 5_000_020.0,
            h0: 300.0,
            hi: 1.6,
            orientation: 0.3,
        },
        Station {
            e0: 500_040.0,
            n0: 5_000_005.0,
            h0: 299.5,
            hi: 1.5,
            orientation: 2.0,
        },
    ];
    let mut checksum = 0.0;
    let setups = stations
        .iter()
        .enumerate()
        .map(|(id, st)| {
            let points: Vec<FramePoint> = (0..per_setup)
                .map(|k| {
                    let t = k as f64 / per_setup as f64;
                    let p = FramePoint {
                        hz: 6.0 * t,
                        v: 0.4 + 1.2 * ((k % 997) as f64 / 997.0),
                        distance: if k % 50 == 7 {
                            None
                        } else {
                            Some(3.0 + 20.0 * ((k % 113) as f64 / 113.0))
                        },
                        intensity: (k % 10) as f32 / 10.0,
                    }
                    .quantised();
                    if let Some(q) = st.point(&p) {
                        checksum += q[0] - st.e0 + q[1] - st.n0 + q[2];
                    }
                    p
                })
                .collect();
            FakeSetup {
                id: id as u16,
                station: *st,
                points,
            }
        })
        .collect();
    (setups, checksum)
}

async fn scan_through(
    faults: Faults,
    points_per_frame: usize,
    per_setup: usize,
) -> (usize, f64, f64, Arc<LinkCounters>) {
    let (setups, expected) = setups(per_setup);
    let returns: usize = setups
        .iter()
        .map(|s| s.points.iter().filter(|p| p.distance.is_some()).count())
        .sum();
    let config = FakeConfig {
        faults,
        points_per_frame,
        ..FakeConfig::default()
    };
    let scanner = FakeScanner::new(setups, config);
    let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let address = listener.local_addr().unwrap().to_string();
    let server = tokio::spawn(scanner.serve(listener));
    let (tx, mut rx) = tokio::sync::mpsc::channel(64);
    let counters = Arc::new(LinkCounters::default());
    let link = tokio::spawn(link::run(LinkConfig::new(address), tx, counters.clone()));
    let mut got = 0usize;
    let mut checksum = 0.0;
    let collect = async {
        while let Some(batch) = rx.recv().await {
            let t = batch.setup.pose.translation;
            for p in &batch.points {
                got += 1;
                // Station e0, n0 are the pose's x, y.
                checksum += p.x - t.x + p.y - t.y + p.z;
            }
        }
    };
    tokio::time::timeout(Duration::from_secs(120), collect)
        .await
        .expect("the scan ends");
    let setups_done = link.await.unwrap().expect("the link succeeds");
    assert_eq!(setups_done, 2);
    server.abort();
    assert_eq!(got, returns, "every return exactly once");
    (got, checksum, expected, counters)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_clean_link_delivers_every_point() {
    let (got, sum, expected, c) = scan_through(Faults::default(), 1024, 100_000).await;
    assert!(got > 190_000);
    assert!(
        (sum - expected).abs() <= 1e-6 * expected.abs(),
        "{sum} vs {expected}"
    );
    assert_eq!(c.reconnects.load(Ordering::Relaxed), 0);
    assert_eq!(c.crc_errors.load(Ordering::Relaxed), 0);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_million_points_arrive_exactly_once_through_faults() {
    let faults = Faults {
        drop: 0.01,
        corrupt: 0.001,
        garbage: 0.02,
        close_after: Some(6_000),
        // A pause longer than the link's idle time: it asks for the
        // status, which the stalled scanner answers late.
        stall: Some((1_000, Duration::from_millis(400))),
        ..Faults::default()
    };
    // 32-point frames (536 bytes) so that 0.1 % byte corruption leaves
    // most frames whole.
    let (_, sum, expected, c) = scan_through(faults, 32, 500_000).await;
    assert!(
        (sum - expected).abs() <= 1e-6 * expected.abs(),
        "{sum} vs {expected}"
    );
    let load = |a: &std::sync::atomic::AtomicU64| a.load(Ordering::Relaxed);
    eprintln!(
        "frames {} crc errors {} gaps {} resent {} duplicates {} skipped bytes {} reconnects {}",
        load(&c.frames),
        load(&c.crc_errors),
        load(&c.gaps),
        load(&c.resent),
        load(&c.duplicates),
        load(&c.skipped_bytes),
        load(&c.reconnects)
    );
    assert!(
        load(&c.reconnects) >= 3,
        "reconnects {}",
        load(&c.reconnects)
    );
    assert!(load(&c.crc_errors) > 0 && load(&c.gaps) > 0 && load(&c.resent) > 0);
    assert!(load(&c.skipped_bytes) > 0);
    assert_eq!(
        load(&c.duplicates),
        0,
        "resuming asks for what is missing only"
    );
}
