//! `fenestra serve`, really started on 127.0.0.1:0 against a really started
//! fake scanner, watched by real clients over TCP (and a Unix socket):
//! the live plan converges to the batch plan, STATUS counts what the
//! scanner sent, slow clients slow no one, kill -9 loses nothing stored,
//! bad commands get ERROR.

mod common;

use std::time::{Duration, Instant};

use common::plans::{assert_same_plan, f};
use common::process::{Client, Process};
use common::{fenestra, fixture, path_str};
use fenestra::building::Building;
use fenestra::simulate::{Simulation, to_scan};
use serde_json::Value;

/// Points with a return in the simulation the fake scanner serves.
fn returns_of(building: &str, points: usize) -> u64 {
    let b = Building::load(&fixture(&format!("buildings/{building}.toml"))).unwrap();
    let mut sim = Simulation::new(b, 1);
    sim.aim_for_points(points);
    to_scan(&sim.run()).point_count() as u64
}

/// Scans a fixture through the daemon (with faults on the line), then
/// checks the live plan against `fenestra fit` of the exported points and
/// the STATUS counters against what the scanner sent.
fn converges(building: &str, points: usize) {
    let n = points.to_string();
    let (_scanner, at) = Process::fake_scanner(
        building,
        &[
            "--points",
            &n,
            "--points-per-frame",
            "64",
            "--drop",
            "0.01",
            "--corrupt",
            "0.0002",
            "--close-after",
            "600",
        ],
    );
    let state = tempfile::tempdir().unwrap();
    let (_daemon, address) = Process::serve(&at, &["--state-dir", path_str(state.path())]);
    let mut client = Client::connect(&address);
    let plan = client.complete_plan();
    let status = client.final_status(&plan);

    let sent = returns_of(building, points);
    assert_eq!(
        status["points_received"], sent,
        "{building}: every point exactly once"
    );
    assert_eq!(status["points_stored"], plan["plan"]["points"]["total"]);
    assert!(
        status["frames_resent"].as_u64().unwrap() > 0,
        "{building}: faults were injected"
    );
    assert!(
        status["reconnects"].as_u64().unwrap() >= 1,
        "{building}: {status}"
    );

    let exported = state.path().join("session.e57");
    let out = fenestra(&["export", path_str(state.path()), path_str(&exported)]);
    assert!(out.status.success(), "{}", common::stderr(&out));
    let fit = fenestra(&["fit", path_str(&exported)]);
    assert!(fit.status.success(), "{}", common::stderr(&fit));
    let batch: Value = serde_json::from_slice(&fit.stdout).unwrap();
    assert_eq!(batch["points"]["total"], plan["plan"]["points"]["total"]);
    assert_same_plan(&plan["plan"], &batch, building);
}

#[test]
fn the_live_plan_of_the_office_is_its_batch_plan() {
    converges("a_office", 200_000);
}

#[test]
fn the_live_plan_of_the_hallway_is_its_batch_plan() {
    converges("b_hallway", 100_000);
}

#[test]
fn the_live_plan_of_four_setups_is_their_batch_plan() {
    converges("c_four_sides", 250_000);
}

#[test]
fn the_live_plan_of_the_rotated_building_is_its_batch_plan() {
    converges("d_rotated", 150_000);
}

#[test]
fn the_live_plan_of_the_obstructed_building_is_its_batch_plan() {
    converges("e_obstructed", 150_000);
}

#[test]
fn the_live_plan_of_the_street_scan_is_its_batch_plan() {
    converges("f_raw_street", 250_000);
}

#[test]
fn walls_appear_while_the_scan_runs_with_stable_ids() {
    let (_scanner, at) =
        Process::fake_scanner("a_office", &["--points", "300000", "--rate", "300000"]);
    let (_daemon, address) = Process::serve(&at, &[]);
    let mut client = Client::connect(&address);
    client.send("?WATCH={\"plan\":true,\"status\":false};");
    let mut versions = Vec::new();
    let mut seen: std::collections::HashMap<u64, Value> = Default::default();
    let mut moved_most = 0.0f64;
    loop {
        let m = client.until("PLAN", Duration::from_secs(60), |_| true);
        versions.push(m["version"].as_u64().unwrap());
        for w in m["plan"]["walls"].as_array().unwrap() {
            let id = w["id"].as_u64().unwrap();
            if let Some(before) = seen.get(&id) {
                // A wall keeping its id is the same wall, grown or refined.
                let n = (&before["normal"], &w["normal"]);
                let dot = f(&n.0[0]) * f(&n.1[0]) + f(&n.0[1]) * f(&n.1[1]);
                moved_most = moved_most.max(dot.clamp(-1.0, 1.0).acos().to_degrees());
            }
            seen.insert(id, w.clone());
        }
        if m["complete"] == true {
            let walls = m["plan"]["walls"].as_array().unwrap().len();
            assert!(walls > 5, "the office has walls: {walls}");
            break;
        }
    }
    assert!(versions.windows(2).all(|v| v[0] < v[1]), "{versions:?}");
    assert!(versions.len() >= 5, "the plan grew in steps: {versions:?}");
    assert!(
        moved_most < 5.0,
        "an id kept its wall: turned {moved_most:.1}°"
    );
}

#[test]
fn deltas_rebuild_the_full_plan() {
    let (_scanner, at) =
        Process::fake_scanner("b_hallway", &["--points", "100000", "--rate", "200000"]);
    let (_daemon, address) = Process::serve(&at, &[]);
    let mut client = Client::connect(&address);
    client.send("?WATCH={\"plan\":true,\"status\":false,\"delta\":true};");
    let first = client.until("PLAN", Duration::from_secs(30), |_| true);
    assert!(first.get("delta").is_none(), "the first PLAN is whole");
    let mut walls: std::collections::BTreeMap<u64, Value> = first["plan"]["walls"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| (w["id"].as_u64().unwrap(), w.clone()))
        .collect();
    let mut version = first["version"].as_u64().unwrap();
    let mut rooms;
    let mut deltas = 0;
    loop {
        let m = client.until("PLAN", Duration::from_secs(60), |_| true);
        assert_eq!(m["delta"], true);
        assert_eq!(
            m["since"].as_u64(),
            Some(version),
            "each delta follows the last"
        );
        version = m["version"].as_u64().unwrap();
        rooms = m["rooms"].clone();
        deltas += 1;
        for id in m["removed"].as_array().unwrap() {
            assert!(
                walls.remove(&id.as_u64().unwrap()).is_some(),
                "removed what it had"
            );
        }
        for w in m["added"]
            .as_array()
            .unwrap()
            .iter()
            .chain(m["changed"].as_array().unwrap())
        {
            walls.insert(w["id"].as_u64().unwrap(), w.clone());
        }
        if m["complete"] == true {
            break;
        }
    }
    assert!(deltas >= 2);
    client.send("?POLL;");
    let full = client.until("PLAN", Duration::from_secs(10), |_| true);
    let expected: Vec<Value> = full["plan"]["walls"].as_array().unwrap().clone();
    let rebuilt: Vec<Value> = walls.into_values().collect();
    let mut expected_sorted = expected.clone();
    expected_sorted.sort_by_key(|w| w["id"].as_u64());
    assert_eq!(rebuilt, expected_sorted);
    // Rooms come whole with every delta.
    assert_eq!(rooms, full["plan"]["rooms"]);
    assert!(!rooms.as_array().unwrap().is_empty());
}

#[test]
fn slow_and_stalled_clients_slow_no_one() {
    let config = tempfile::NamedTempFile::new().unwrap();
    std::fs::write(
        config.path(),
        "[clients]\nwrite_timeout_ms = 3000\nsend_buffer_bytes = 4096\nstatus_interval_ms = 100\n",
    )
    .unwrap();
    let (_scanner, at) =
        Process::fake_scanner("a_office", &["--points", "300000", "--rate", "150000"]);
    let (_daemon, address) = Process::serve(&at, &["--config", path_str(config.path())]);
    // Subscribes and never reads again.
    let mut stalled = Client::connect_with_window(&address, 4096);
    stalled.send("?WATCH={\"plan\":true,\"status\":true};");
    // Reads, but slowly (25 kB/s), through a small window, on a thread of
    // its own.
    let mut slow = Client::connect_with_window(&address, 4096);
    slow.send("?WATCH={\"plan\":true,\"status\":false};");
    let slow = std::thread::spawn(move || {
        let mut most_skipped = 0;
        loop {
            let m = slow
                .next_slowly(Duration::from_millis(20))
                .expect("the slow client is kept");
            if m["class"] != "PLAN" {
                continue;
            }
            most_skipped = most_skipped.max(m["skipped"].as_u64().unwrap());
            if m["complete"] == true {
                return most_skipped;
            }
        }
    });
    let mut quick = Client::connect(&address);
    let plan = quick.complete_plan();
    let most_skipped = slow.join().unwrap();
    assert!(
        most_skipped > 0,
        "the slow client skipped to the latest plans"
    );
    let status = quick.final_status(&plan);
    assert_eq!(status["points_received"], returns_of("a_office", 300_000));
    assert_eq!(status["points_stored"], plan["plan"]["points"]["total"]);
    // The stalled client was dropped: what it has buffered ends in EOF.
    assert!(
        stalled.closed_within(Duration::from_secs(30)),
        "the stalled client is dropped"
    );
}

#[test]
fn kill_9_loses_no_stored_point() {
    let (_scanner, at) =
        Process::fake_scanner("a_office", &["--points", "300000", "--rate", "150000"]);
    let state = tempfile::tempdir().unwrap();
    let dir = path_str(state.path()).to_string();
    let (mut daemon, address) = Process::serve(&at, &["--state-dir", &dir]);
    let mut client = Client::connect(&address);
    client.send("?WATCH={\"plan\":false,\"status\":true};");
    let before = client.until("STATUS", Duration::from_secs(60), |s| {
        s["points_stored"].as_u64().unwrap() > 60_000
    });
    daemon.kill();
    let stored = before["points_stored"].as_u64().unwrap();

    let (_daemon, address) = Process::serve(&at, &["--state-dir", &dir]);
    let mut client = Client::connect(&address);
    client.send("?WATCH={\"plan\":true,\"status\":false};");
    let resumed = client.until("PLAN", Duration::from_secs(30), |m| m["version"] != 0);
    assert!(
        resumed["plan"]["points"]["total"].as_u64().unwrap() >= stored,
        "resumed {} of {stored} stored points",
        resumed["plan"]["points"]["total"]
    );
    // The scan goes on where it stood and ends where a clean one would.
    let plan = client.complete_plan();
    let export = state.path().join("session.ptx");
    let out = fenestra(&["export", &dir, path_str(&export)]);
    assert!(out.status.success(), "{}", common::stderr(&out));
    let fit = fenestra(&["fit", path_str(&export)]);
    let batch: Value = serde_json::from_slice(&fit.stdout).unwrap();
    assert_same_plan(&plan["plan"], &batch, "after kill -9");
}

#[test]
fn a_since_is_honoured_only_within_the_session_that_numbered_it() {
    let (_scanner, at) = Process::fake_scanner("b_hallway", &["--points", "40000"]);
    let (_daemon, address) = Process::serve(&at, &[]);
    let mut first = Client::connect(&address);
    let hello = first.next().unwrap();
    let session = hello["session"].as_str().unwrap().to_string();
    assert_eq!(session.len(), 16, "{hello}");
    let plan = first.complete_plan();
    assert_eq!(plan["session"], session.as_str());
    let version = plan["version"].as_u64().unwrap();
    let since = |session: &str| {
        let mut c = Client::connect(&address);
        c.send(&format!(
            "?WATCH={{\"delta\":true,\"since\":{version},\"session\":\"{session}\"}};"
        ));
        c.until("PLAN", Duration::from_secs(30), |_| true)
    };
    // The same session: a delta against what the client has (nothing new).
    let delta = since(&session);
    assert_eq!(
        (delta["delta"].as_bool(), delta["since"].as_u64()),
        (Some(true), Some(version))
    );
    assert_eq!(delta["added"].as_array().map(Vec::len), Some(0));
    // Another daemon's version numbers mean other plans: a whole one.
    let whole = since("0123456789abcdef");
    assert!(whole.get("delta").is_none(), "{whole}");
    assert_eq!(whole["plan"], plan["plan"]);
}

#[test]
fn bad_commands_get_error_and_the_session_goes_on() {
    let (_scanner, at) =
        Process::fake_scanner("b_hallway", &["--points", "50000", "--rate", "100000"]);
    let (_daemon, address) = Process::serve(&at, &[]);
    let mut watcher = Client::connect(&address);
    watcher.send("?WATCH={\"plan\":true,\"status\":false};");
    let mut bad = Client::connect(&address);
    assert_eq!(bad.next().unwrap()["class"], "VERSION");
    for (command, says) in [
        ("?FROB;", "unknown command"),
        ("hello", "start with '?'"),
        ("?WATCH={\"plan\":", "?WATCH"),
        (&"?".repeat(10_000), "longer than 4096 bytes"),
    ] {
        bad.send(command);
        let e = bad.until("ERROR", Duration::from_secs(10), |_| true);
        assert!(
            e["message"].as_str().unwrap().contains(says),
            "{command:.20}: {e}"
        );
    }
    bad.send("?DEVICES;");
    let d = bad.until("DEVICES", Duration::from_secs(10), |_| true);
    assert_eq!(d["devices"][0]["path"], format!("tcp://{at}"));
    bad.send("?POLL;");
    bad.until("PLAN", Duration::from_secs(10), |_| true);
    let plan = watcher.until("PLAN", Duration::from_secs(60), |m| m["complete"] == true);
    assert!(plan["plan"]["walls"].as_array().unwrap().len() >= 2);
}

#[test]
fn the_unix_socket_and_the_terminal_client_speak_the_same_protocol() {
    let (_scanner, at) = Process::fake_scanner("b_hallway", &["--points", "50000"]);
    let dir = tempfile::tempdir().unwrap();
    let socket = dir.path().join("fenestra.sock");
    // A socket left by a daemon that died is replaced.
    std::os::unix::net::UnixListener::bind(&socket).unwrap();
    let (_daemon, address) = Process::serve(&at, &["--unix", path_str(&socket)]);
    for target in [address.clone(), format!("unix:{}", socket.display())] {
        let out = fenestra(&["watch", &target, "--until-complete"]);
        assert!(out.status.success(), "{}", common::stderr(&out));
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.contains("complete"), "{text}");
        assert!(text.contains("story 0: ceiling"), "{text}");
        assert!(text.contains(" walls"), "{text}");
    }
}

#[test]
fn a_file_where_the_unix_socket_goes_is_left_alone() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("notes.txt");
    std::fs::write(&path, "the surveyor's notes\n").unwrap();
    let out = fenestra(&[
        "serve",
        "--scanner",
        "tcp://127.0.0.1:9",
        "--listen",
        "",
        "--http",
        "",
        "--unix",
        path_str(&path),
    ]);
    let err = common::stderr(&out);
    assert!(!out.status.success(), "{err}");
    assert!(err.contains("is not a socket"), "{err}");
    assert_eq!(
        std::fs::read_to_string(&path).unwrap(),
        "the surveyor's notes\n"
    );
}

#[test]
fn the_demo_runs_a_scan_end_to_end() {
    let start = Instant::now();
    let out = fenestra(&[
        "demo",
        "--listen",
        "127.0.0.1:0",
        "--http",
        "127.0.0.1:0",
        "--points",
        "60000",
        "--rate",
        "1000000",
        "--until-done",
    ]);
    assert!(out.status.success(), "{}", common::stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("watch with: fenestra watch 127.0.0.1:"),
        "{text}"
    );
    assert!(
        text.contains("scan done:") && text.contains(" walls"),
        "{text}"
    );
    eprintln!("demo took {:.1} s", start.elapsed().as_secs_f64());
}

#[test]
fn the_effective_config_is_printed_and_bad_files_are_named() {
    let out = fenestra(&["serve", "--scanner", "tcp://127.0.0.1:1", "--print-config"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    let v: toml::Value = toml::from_str(&text).unwrap();
    assert_eq!(v["scanner"]["address"].as_str(), Some("tcp://127.0.0.1:1"));
    assert_eq!(v["store"]["voxel"].as_float(), Some(0.01));

    let file = tempfile::NamedTempFile::new().unwrap();
    std::fs::write(
        file.path(),
        "[store]\nvoxel = 0.02\n[fit]\npublish_every = 3\n",
    )
    .unwrap();
    let out = fenestra(&["serve", "--config", path_str(file.path()), "--print-config"]);
    assert_eq!(out.status.code(), Some(2));
    let e = common::stderr(&out);
    assert!(
        e.contains(path_str(file.path())) && e.contains("publish_every"),
        "{e}"
    );
    assert!(e.contains("line 4"), "{e}");
}
