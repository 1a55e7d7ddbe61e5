//! Real instruments in the field, through the real `fenestra serve`: a
//! plain GeoCOM instrument (the fake scanner with `--plain`) measured point
//! by point on a `--grid`, over TCP and over a pty, at a total station's
//! pace too; and setups dropped as files into a watched folder.

mod common;

use std::time::Duration;

use common::path_str;
use common::plans::f;
use common::process::{Client, Process};
use serde_json::Value;

/// The office's facade, seen from its setup 14 m south of it: azimuths
/// through north, from 5° below the horizon to 30° above.
const FACADE: &str = "300:60:-5:30:0.5";

/// The walls of `plan` near the line y = `y` (the office's facade is y = 0).
fn walls_along_y(plan: &Value, y: f64) -> usize {
    plan["walls"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|w| (f(&w["start"][1]) - y).abs() < 0.3 && (f(&w["end"][1]) - y).abs() < 0.3)
        .count()
}

/// The STATUS of a finished point-by-point scan: one setup, every
/// direction measured, nothing left to wait for.
fn assert_finished_grid(status: &Value) {
    assert_eq!(status["setups_done"], 1, "{status}");
    assert_eq!(status["setup_progress"], 1.0, "{status}");
    assert_eq!(status["eta_seconds"], 0.0, "{status}");
    assert!(status["error"].is_null(), "{status}");
}

#[test]
fn a_plain_geocom_instrument_is_scanned_point_by_point_through_the_daemon() {
    let (_scanner, at) = Process::fake_scanner("a_office", &["--plain"]);
    let (_daemon, address) = Process::serve(&at, &["--grid", FACADE]);
    let mut client = Client::connect(&address);
    let plan = client.complete_plan();
    let status = client.final_status(&plan);
    assert_finished_grid(&status);
    // 241 azimuths × 71 elevations; those into the sky return nothing.
    let received = status["points_received"].as_u64().unwrap();
    assert!(received > 5_000 && received <= 241 * 71, "{status}");
    assert!(walls_along_y(&plan["plan"], 0.0) >= 1, "the facade: {plan}");
}

#[test]
fn a_plain_geocom_instrument_is_scanned_over_a_serial_line() {
    let office = common::fixture("buildings/a_office.toml");
    let (_scanner, mut path) = Process::start(
        &[
            "fake-scanner",
            "--building",
            path_str(&office),
            "--plain",
            "--pty",
        ],
        &["serial on "],
    );
    let url = format!("serial://{}?baud=115200", path.remove(0));
    // A coarser window: a serial line carries fewer requests a second.
    let (_daemon, address) = Process::serve(&url, &["--grid", "330:30:-5:30:1"]);
    let mut client = Client::connect(&address);
    let plan = client.complete_plan();
    let status = client.final_status(&plan);
    assert_finished_grid(&status);
    assert!(walls_along_y(&plan["plan"], 0.0) >= 1, "the facade: {plan}");
}

/// At a total station's pace (20 points a second here) the plan still
/// grows while the scan runs: the refit's time floor calls for one long
/// before the store's growth would, and STATUS tells the time left.
#[test]
fn at_a_total_stations_pace_the_plan_is_refitted_and_the_time_left_told() {
    let (_scanner, at) = Process::fake_scanner("a_office", &["--plain", "--rate", "20"]);
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("fenestra.toml");
    std::fs::write(&config, "[fit]\nrefit_interval_ms = 1000\n").unwrap();
    // 11 × 11 directions on the facade: about six seconds.
    let (_daemon, address) = Process::serve(
        &at,
        &["--grid", "350:10:0:20:2", "--config", path_str(&config)],
    );
    let mut client = Client::connect(&address);
    client.send("?WATCH={\"status\":true};");
    let scanning = client.until("STATUS", Duration::from_secs(60), |s| {
        s["scanner"] == "scanning" && s["refits"].as_u64() >= Some(1)
    });
    let progress = f(&scanning["setup_progress"]);
    assert!(progress > 0.0 && progress < 1.0, "{scanning}");
    let eta = client.until("STATUS", Duration::from_secs(60), |s| {
        s["scanner"] == "scanning" && s["eta_seconds"].is_number()
    });
    // What is left of 121 directions at 20 a second, give or take.
    let left = (1.0 - f(&eta["setup_progress"])) * 121.0 / 20.0;
    let told = f(&eta["eta_seconds"]);
    assert!(
        (told - left).abs() < 0.5 * left + 1.0,
        "told {told} s, left {left} s"
    );
    let plan = client.complete_plan();
    assert_finished_grid(&client.final_status(&plan));
}

/// The blocks of a simulated PTX, one file's text each: the setups a
/// scanner's field software would export one by one.
fn setups_as_ptx(building: &str, points: usize, dir: &std::path::Path) -> Vec<String> {
    let all = dir.join("all.ptx");
    let model = common::fixture(&format!("buildings/{building}.toml"));
    let n = points.to_string();
    let out = common::fenestra(&[
        "simulate",
        path_str(&model),
        "--points",
        &n,
        "-q",
        "-o",
        path_str(&all),
    ]);
    assert!(out.status.success(), "{}", common::stderr(&out));
    let text = std::fs::read_to_string(&all).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let mut blocks = Vec::new();
    let mut at = 0;
    while at < lines.len() {
        let count = |i: usize| lines[at + i].trim().parse::<usize>().unwrap();
        let end = at + 10 + count(0) * count(1);
        blocks.push(lines[at..end].join("\n") + "\n");
        at = end;
    }
    blocks
}

/// A daemon on a watched folder, its settle time short for the test.
fn serve_folder(folder: &std::path::Path, state: &std::path::Path) -> (Process, String) {
    let config = state.with_extension("toml");
    std::fs::write(&config, "[scanner]\nsettle_ms = 1000\npoll_ms = 100\n").unwrap();
    let url = format!("dir://{}", folder.display());
    let state = path_str(state);
    Process::serve(&url, &["--state-dir", state, "--config", path_str(&config)])
}

/// Points in the plan published as complete once `expected` are in.
fn complete_plan_of(client: &mut Client, expected: u64) -> Value {
    client.until("PLAN", Duration::from_secs(120), |m| {
        m["complete"] == true && m["plan"]["points"]["total"].as_u64() == Some(expected)
    })
}

/// Two setups dropped one after the other, the first written slowly
/// under its own name, the second as NAME.part and renamed: the live
/// plan is `fenestra fit` of both files, and the half-written file was
/// never read.
#[test]
fn setups_dropped_into_a_watched_folder_give_the_plan_of_both_files() {
    let work = tempfile::tempdir().unwrap();
    let blocks = setups_as_ptx("d_rotated", 60_000, work.path());
    assert_eq!(blocks.len(), 2);
    let folder = work.path().join("scans");
    std::fs::create_dir(&folder).unwrap();
    let (_daemon, address) = serve_folder(&folder, &work.path().join("state"));
    let mut client = Client::connect(&address);
    client.send("?WATCH={\"plan\":true,\"status\":true};");

    // Written in four parts, each sooner than the settle time.
    let one = folder.join("one.ptx");
    let mut file = std::fs::File::create(&one).unwrap();
    let bytes = blocks[0].as_bytes();
    for part in bytes.chunks(bytes.len().div_ceil(4)) {
        std::io::Write::write_all(&mut file, part).unwrap();
        file.sync_data().unwrap();
        std::thread::sleep(Duration::from_millis(300));
    }
    drop(file);
    let two = folder.join("two.ptx");
    let part = folder.join("two.ptx.part");
    std::fs::write(&part, &blocks[1]).unwrap();
    std::fs::rename(&part, &two).unwrap();

    let fit = common::fenestra(&["fit", path_str(&one), path_str(&two)]);
    assert!(fit.status.success(), "{}", common::stderr(&fit));
    let batch: Value = serde_json::from_slice(&fit.stdout).unwrap();
    let total = batch["points"]["total"].as_u64().unwrap();
    let plan = complete_plan_of(&mut client, total);
    common::plans::assert_same_plan(&plan["plan"], &batch, "the folder's two setups");
    let status = client.until("STATUS", Duration::from_secs(10), |s| s["files_taken"] == 2);
    assert_eq!(status["setups_done"], 2, "{status}");
    assert_eq!(
        status["points_received"], total,
        "no point read twice: {status}"
    );
    assert_eq!(status["files_failed"], serde_json::json!([]), "{status}");
    client.send("?DEVICES;");
    let devices = client.until("DEVICES", Duration::from_secs(10), |_| true);
    let device = &devices["devices"][0];
    assert_eq!(device["path"], format!("dir://{}", folder.display()));
    assert_eq!(device["driver"], "watched folder of setup files");
    // Each setup keeps its own pose, renumbered after the ones before.
    let setups = plan["plan"]["setups"].as_array().unwrap();
    assert_eq!(setups.len(), 2, "{setups:?}");
}

/// A PLY of two setups merged, no pose recorded, dropped into the folder,
/// and the same points as an E57 whose poses are the identity (its
/// points placed already): the daemon tells the setups by the order of
/// the points, as `fenestra fit` of the file does, and the live plan is
/// that fit's.
#[test]
fn a_file_that_records_no_setup_is_taken_as_the_setups_its_order_tells() {
    let work = tempfile::tempdir().unwrap();
    let (ply, e57, truth) = (
        work.path().join("both.ply"),
        work.path().join("both.e57"),
        work.path().join("truth.json"),
    );
    let model = common::fixture("buildings/d_rotated.toml");
    let out = common::fenestra(&[
        "simulate",
        path_str(&model),
        "--points",
        "60000",
        "-q",
        "-o",
        path_str(&ply),
        "--truth",
        path_str(&truth),
    ]);
    assert!(out.status.success(), "{}", common::stderr(&out));
    let out = common::fenestra(&["convert", path_str(&ply), path_str(&e57), "-q"]);
    assert!(out.status.success(), "{}", common::stderr(&out));
    let truth: Value = serde_json::from_slice(&std::fs::read(&truth).unwrap()).unwrap();
    for scan in [&ply, &e57] {
        let kind = scan.extension().unwrap().to_string_lossy();
        let state = work.path().join(format!("state-{kind}"));
        let folder = state.with_extension("scans");
        std::fs::create_dir(&folder).unwrap();
        let (_daemon, address) = serve_folder(&folder, &state);
        let mut client = Client::connect(&address);
        client.send("?WATCH={\"plan\":true,\"status\":true};");
        let name = scan.file_name().unwrap();
        let part = folder.join("incoming.part");
        std::fs::copy(scan, &part).unwrap();
        std::fs::rename(&part, folder.join(name)).unwrap();

        let fit = common::fenestra(&["fit", path_str(scan)]);
        assert!(fit.status.success(), "{}", common::stderr(&fit));
        let batch: Value = serde_json::from_slice(&fit.stdout).unwrap();
        let total = batch["points"]["total"].as_u64().unwrap();
        let plan = complete_plan_of(&mut client, total);
        common::plans::assert_same_plan(&plan["plan"], &batch, &scan.display().to_string());
        let status = client.until("STATUS", Duration::from_secs(10), |s| s["files_taken"] == 1);
        assert_eq!(status["setups_done"], 2, "{status}");
        let setups = plan["plan"]["setups"].as_array().unwrap();
        assert_eq!(setups.len(), 2, "{setups:?}");
        for (told, stood) in setups.iter().zip(truth["setups"].as_array().unwrap()) {
            let off = (0..3)
                .map(|k| (f(&told["position"][k]) - f(&stood["position"][k])).abs())
                .fold(0.0, f64::max);
            assert!(
                off < 0.02,
                "{}: told {told}, stood at {stood}",
                scan.display()
            );
        }
    }
}

/// Restarted on the same folder, the daemon resumes from its journal and
/// takes neither file again, nor the same content under a new name; a
/// file that cannot be read is an ERROR and a STATUS entry, and the rest
/// goes on.
#[test]
fn a_restart_takes_no_file_twice_and_a_bad_file_is_reported() {
    let work = tempfile::tempdir().unwrap();
    let blocks = setups_as_ptx("d_rotated", 30_000, work.path());
    let folder = work.path().join("scans");
    std::fs::create_dir(&folder).unwrap();
    for (k, b) in blocks.iter().enumerate() {
        std::fs::write(folder.join(format!("setup{k}.ptx")), b).unwrap();
    }
    let state = work.path().join("state");
    let (mut daemon, address) = serve_folder(&folder, &state);
    let mut client = Client::connect(&address);
    client.send("?WATCH={\"plan\":true,\"status\":true};");
    let first = client.until("PLAN", Duration::from_secs(120), |m| m["complete"] == true);
    let total = first["plan"]["points"]["total"].as_u64().unwrap();
    let status = client.until("STATUS", Duration::from_secs(10), |s| s["files_taken"] == 2);
    let received = status["points_received"].as_u64().unwrap();
    daemon.kill();

    let (_daemon, address) = serve_folder(&folder, &state);
    let mut client = Client::connect(&address);
    client.send("?WATCH={\"plan\":true,\"status\":true};");
    complete_plan_of(&mut client, total);
    // The same content under a new name, then a file that is no PTX,
    // both renamed in, in that order.
    for (name, text) in [("again.ptx", blocks[0].as_str()), ("bad.ptx", "12\nrows\n")] {
        let part = folder.join(format!("{name}.part"));
        std::fs::write(&part, text).unwrap();
        std::fs::rename(&part, folder.join(name)).unwrap();
    }
    let error = client.until("ERROR", Duration::from_secs(30), |_| true);
    let message = error["message"].as_str().unwrap();
    assert!(
        message.contains("bad.ptx") && message.contains("line 2"),
        "{message}"
    );
    let status = client.until("STATUS", Duration::from_secs(10), |s| {
        s["files_failed"].as_array().is_some_and(|f| !f.is_empty())
    });
    assert_eq!(
        status["points_received"], received,
        "nothing taken twice: {status}"
    );
    assert_eq!(
        status["files_taken"], 3,
        "two journaled and the bad one: {status}"
    );
    let failed = &status["files_failed"][0];
    assert!(
        failed["path"].as_str().unwrap().ends_with("bad.ptx"),
        "{failed}"
    );
    assert_eq!(status["scanner"], "watching", "the rest goes on: {status}");
}
