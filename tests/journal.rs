//! The journal under faults (protocol/journal.md): a daemon with a state
//! directory, really started against the fake scanner, stopped, starved
//! of disk and doubled, and what `fenestra export` then finds in it.

mod common;

use std::path::Path;
use std::time::{Duration, Instant};

use common::process::{Client, Process};
use common::{fenestra, path_str};
use serde_json::Value;

/// A daemon scanning `building` into a fresh state directory, and a
/// client watching its STATUS once it has stored `stored` points.
struct Journaled {
    _scanner: Process,
    at: String,
    state: tempfile::TempDir,
    daemon: Process,
    client: Client,
}

impl Journaled {
    fn start(building: &str, points: &str, rate: &str, stored: u64) -> Journaled {
        let (scanner, at) = Process::fake_scanner(building, &["--points", points, "--rate", rate]);
        let state = tempfile::tempdir().unwrap();
        let (daemon, address) = Process::serve(&at, &["--state-dir", path_str(state.path())]);
        let mut client = Client::connect(&address);
        client.send("?WATCH={\"plan\":false,\"status\":true};");
        client.until("STATUS", Duration::from_secs(60), |s| {
            s["points_stored"].as_u64().unwrap() > stored
        });
        Journaled {
            _scanner: scanner,
            at,
            state,
            daemon,
            client,
        }
    }

    fn dir(&self) -> &str {
        path_str(self.state.path())
    }
}

/// The points `fenestra export` finds in a state directory.
fn exported_points(state: &Path) -> u64 {
    let export = state.join("session.ptx");
    let out = fenestra(&["export", path_str(state), path_str(&export)]);
    assert!(out.status.success(), "{}", common::stderr(&out));
    let info = fenestra(&["info", "--json", path_str(&export)]);
    let info: Value = serde_json::from_slice(&info.stdout).unwrap();
    info["points"].as_u64().unwrap()
}

#[test]
fn sigterm_mid_scan_stops_within_seconds_and_keeps_every_point_it_counted() {
    let mut j = Journaled::start("a_office", "300000", "150000", 60_000);
    let pid = j.daemon.child.id().to_string();
    let term = std::process::Command::new("kill")
        .args(["-TERM", &pid])
        .status();
    assert!(term.unwrap().success());
    let asked = Instant::now();
    // A last STATUS, then the connection closes.
    let mut last = None;
    while let Some(m) = j.client.next() {
        if m["class"] == "STATUS" {
            last = Some(m);
        }
    }
    let last = last.expect("a last STATUS");
    let code = loop {
        if let Some(status) = j.daemon.child.try_wait().unwrap() {
            break status.code();
        }
        assert!(asked.elapsed() < Duration::from_secs(10), "still running");
        std::thread::sleep(Duration::from_millis(20));
    };
    assert_eq!(code, Some(0));
    assert!(
        asked.elapsed() < Duration::from_secs(6),
        "{:?}",
        asked.elapsed()
    );
    assert_ne!(last["scanner"], "finished", "stopped mid-scan");
    assert_eq!(
        Some(exported_points(j.state.path())),
        last["points_stored"].as_u64()
    );
}

#[test]
fn a_journal_that_cannot_write_counts_nothing_more_and_recovers_every_point() {
    let mut j = Journaled::start("a_office", "300000", "60000", 20_000);
    // The disk is full: no byte more fits in the journal (a file-size
    // limit on the running daemon, so writes fail with EFBIG).
    let pid = j.daemon.child.id().to_string();
    let size = std::fs::metadata(j.state.path().join("journal.fnj"))
        .unwrap()
        .len();
    let limit = |l: &str| {
        let out = std::process::Command::new("prlimit")
            .args(["--pid", &pid, &format!("--fsize={l}:unlimited")])
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", common::stderr(&out));
    };
    limit(&size.to_string());
    let failed = j.client.until("STATUS", Duration::from_secs(30), |s| {
        s["journal"] == "failed"
    });
    assert!(
        failed["journal_error"].as_str().unwrap().contains("large"),
        "{failed}"
    );
    // While it fails, nothing more counts as stored.
    let later = j.client.until("STATUS", Duration::from_secs(30), |s| {
        s["points_received"].as_u64() > failed["points_received"].as_u64().map(|n| n + 20_000)
    });
    assert_eq!(later["journal"], "failed");
    assert_eq!(later["points_stored"], failed["points_stored"]);
    // Room again: the journal is written again and every point counts.
    limit("unlimited");
    j.client
        .until("STATUS", Duration::from_secs(30), |s| s["journal"] == "ok");
    let plan = j.client.complete_plan();
    let status = j.client.final_status(&plan);
    assert_eq!(status["points_stored"], plan["plan"]["points"]["total"]);
    assert!(status["journal_errors"].as_u64() >= Some(1));
    assert_eq!(
        Some(exported_points(j.state.path())),
        plan["plan"]["points"]["total"].as_u64()
    );
}

#[test]
fn a_second_daemon_on_the_same_state_directory_is_refused() {
    let mut j = Journaled::start("b_hallway", "60000", "60000", 0);
    let scanner = format!("tcp://{}", j.at);
    let second = fenestra(&[
        "serve",
        "--scanner",
        &scanner,
        "--listen",
        "127.0.0.1:0",
        "--http",
        "",
        "--state-dir",
        j.dir(),
    ]);
    let err = common::stderr(&second);
    assert_eq!(second.status.code(), Some(2), "{err}");
    let holder = format!(
        "state directory {} is in use by pid {}",
        j.dir(),
        j.daemon.child.id()
    );
    assert!(err.contains(&holder), "{err}");
    // The first goes on undisturbed, and its journal holds the whole scan.
    let plan = j.client.complete_plan();
    let status = j.client.final_status(&plan);
    assert_eq!(
        Some(exported_points(j.state.path())),
        status["points_stored"].as_u64()
    );
}
