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
