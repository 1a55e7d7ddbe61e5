//! Recorded scanner sessions (fixtures/sessions/): each `.bin` decodes to
//! its `.expect.json`, and recording the same exchange again gives the
//! same bytes. `FENESTRA_REGENERATE_SESSIONS=1` rewrites both after a
//! deliberate change to the wire format.

mod common;

use fenestra::scanner::fake::{FakeConfig, FakeSetup, Faults};
use fenestra::scanner::session::{self, Decoded};
use fenestra::scanner::{FramePoint, Station};

fn setup() -> Vec<FakeSetup> {
    let station = Station {
        e0: 500_010.0,
        n0: 5_000_020.0,
        h0: 300.0,
        hi: 1.6,
        orientation: 0.25,
    };
    let points = (0..2000)
        .map(|k| {
            FramePoint {
                hz: 0.003 * k as f64,
                v: 0.5 + 0.0004 * k as f64,
                distance: if k % 40 == 13 {
                    None
                } else {
                    Some(4.0 + 0.01 * (k % 300) as f64)
                },
                intensity: (k % 7) as f32 / 7.0,
            }
            .quantised()
        })
        .collect();
    vec![FakeSetup {
        id: 0,
        station,
        points,
    }]
}

fn sessions() -> Vec<(&'static str, FakeConfig)> {
    let base = FakeConfig {
        points_per_frame: 128,
        seed: 7,
        ..FakeConfig::default()
    };
    vec![
        ("clean", base.clone()),
        (
            "faulty",
            FakeConfig {
                faults: Faults {
                    drop: 0.1,
                    corrupt: 0.0005,
                    garbage: 0.3,
                    ..Faults::default()
                },
                ..base
            },
        ),
    ]
}

#[tokio::test]
async fn recorded_sessions_decode_to_what_they_must_and_record_the_same() {
    let dir = common::fixture("sessions");
    let regenerate = std::env::var_os("FENESTRA_REGENERATE_SESSIONS").is_some();
    for (name, config) in sessions() {
        let bin = dir.join(format!("{name}.bin"));
        let expect = dir.join(format!("{name}.expect.json"));
        let recorded = session::record(setup(), config).await.unwrap();
        if regenerate {
            std::fs::create_dir_all(&dir).unwrap();
            std::fs::write(&bin, &recorded).unwrap();
            let decoded = session::decode(&recorded);
            std::fs::write(
                &expect,
                serde_json::to_string_pretty(&decoded).unwrap() + "\n",
            )
            .unwrap();
        }
        let stored = std::fs::read(&bin).unwrap();
        assert!(
            stored == recorded,
            "{name}: the wire bytes changed; if on purpose, regenerate"
        );
        let want: Decoded = serde_json::from_slice(&std::fs::read(&expect).unwrap()).unwrap();
        assert_eq!(session::decode(&stored), want, "{name}");
    }
}

#[test]
fn the_faulty_session_lost_frames_and_the_clean_one_none() {
    let dir = common::fixture("sessions");
    let read = |n: &str| -> Decoded {
        serde_json::from_slice(&std::fs::read(dir.join(format!("{n}.expect.json"))).unwrap())
            .unwrap()
    };
    let (clean, faulty) = (read("clean"), read("faulty"));
    assert_eq!(clean.frames, (0..16).collect::<Vec<u32>>());
    assert_eq!(clean.points, 2000);
    assert_eq!(clean.skipped_bytes, 0);
    assert_eq!(clean.lines.len(), 5);
    assert!(faulty.frames.len() < 16 && faulty.skipped_bytes > 0);
    // Faults touch frames only: every reply is there (garbage can happen
    // to hold a line of its own, such as `?`).
    assert!(clean.lines.iter().all(|l| faulty.lines.contains(l)));
}
