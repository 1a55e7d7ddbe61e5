//! `fenestra suggest`, really run on a simulated first setup: where the
//! tripod goes next, and what that setup then really adds, by the
//! simulator's truth.

mod common;

use common::{fenestra, fixture, path_str};
use serde_json::Value;

/// Truth wall faces with at least this many returns count as seen.
const SEEN: u64 = 50;

fn simulate(dir: &std::path::Path, name: &str, setup: &str) -> Value {
    let (scan, truth) = (
        dir.join(format!("{name}.ptx")),
        dir.join(format!("{name}.json")),
    );
    let out = fenestra(&[
        "simulate",
        path_str(&fixture("buildings/c_four_sides.toml")),
        &format!("--setup={setup}"),
        "--fov",
        "360",
        "--points",
        "100000",
        "-q",
        "-o",
        path_str(&scan),
        "--truth",
        path_str(&truth),
    ]);
    assert!(out.status.success(), "{}", common::stderr(&out));
    serde_json::from_str(&std::fs::read_to_string(truth).unwrap()).unwrap()
}

fn seen(truth: &Value) -> Vec<bool> {
    truth["walls"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w["returns"].as_u64().unwrap() >= SEEN)
        .collect()
}

/// Faces `second` sees that `first` did not.
fn added(first: &Value, second: &Value) -> usize {
    seen(first)
        .iter()
        .zip(seen(second))
        .filter(|(a, b)| !**a && *b)
        .count()
}

#[test]
fn the_suggested_setup_stands_outside_and_adds_more_than_the_rule_of_thumb() {
    let dir = tempfile::tempdir().unwrap();
    // The building (24 × 18 m) from its south side, all round.
    let first = simulate(dir.path(), "first", "12,-12,1.6");
    assert_eq!(
        first["setups"].as_array().unwrap().len(),
        1,
        "--setup replaces the model's"
    );
    let out = fenestra(&["suggest", path_str(&dir.path().join("first.ptx"))]);
    assert!(out.status.success(), "{}", common::stderr(&out));
    let found: Value = serde_json::from_slice(&out.stdout).unwrap();
    let suggestions = found["suggestions"].as_array().unwrap();
    assert_eq!(suggestions.len(), 3, "{found}");
    for s in suggestions {
        let p: Vec<f64> = s["position"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let inside = (0.0..=24.0).contains(&p[0]) && (0.0..=18.0).contains(&p[1]);
        assert!(!inside, "outside the footprint: {s}");
        assert!(
            (p[2] - 1.6).abs() < 0.3,
            "at the setup's height over flat ground: {s}"
        );
        assert!(s["expected"]["walls"].as_u64().unwrap() > 0, "{s}");
        assert!(!s["reason"].as_str().unwrap().is_empty(), "{s}");
    }
    let seen_so_far = &found["seen"];
    let fraction = seen_so_far["interior_seen_fraction"].as_f64().unwrap();
    assert!(fraction > 0.0 && fraction < 1.0, "{seen_so_far}");

    let best = &suggestions[0]["position"];
    let at = format!("{},{},{}", best[0], best[1], best[2]);
    let suggested = simulate(dir.path(), "suggested", &at);
    // The rule of thumb: the other side, mirrored through the centre.
    let thumb = simulate(dir.path(), "thumb", "12,30,1.6");
    let (by_suggestion, by_thumb) = (added(&first, &suggested), added(&first, &thumb));
    assert!(
        by_suggestion >= by_thumb && by_suggestion > 0,
        "suggested {at} adds {by_suggestion} faces, the rule of thumb {by_thumb}"
    );
}

#[test]
fn bad_suggest_arguments_are_named() {
    let out = fenestra(&["suggest", "nowhere.ptx", "--fov", "400"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        common::stderr(&out).contains("--fov"),
        "{}",
        common::stderr(&out)
    );
}

/// The daemon makes suggestions with the refit after each setup and at
/// the end of the scan: pushed to watchers (SUGGEST), on `?SUGGEST;`, and
/// at `GET /api/suggest`.
#[test]
fn the_daemon_suggests_the_next_setup_as_setups_end() {
    use common::process::{Client, Process};
    use std::time::Duration;
    let (_scanner, at) =
        Process::fake_scanner("c_four_sides", &["--points", "60000", "--rate", "30000"]);
    let (daemon, address) = Process::serve(&at, &[]);
    let mut client = Client::connect(&address);
    client.send("?WATCH={\"plan\":true,\"status\":false,\"suggest\":true};");
    // The complete plan, and the suggestions made from all its points
    // (pushed after it, or before it when the last refit had them).
    let (mut total, mut pushed) = (None, Vec::new());
    let start = std::time::Instant::now();
    while start.elapsed() < Duration::from_secs(120) {
        let m = client.next().expect("the daemon keeps the connection");
        match m["class"].as_str() {
            Some("PLAN") if m["complete"] == true => total = m["plan"]["points"]["total"].as_u64(),
            Some("SUGGEST") => pushed.push(m["points"].as_u64()),
            _ => {}
        }
        if total.is_some() && pushed.contains(&total) {
            break;
        }
    }
    assert!(
        total.is_some() && pushed.contains(&total),
        "{total:?} {pushed:?}"
    );
    // One after a setup ended, before the last.
    assert!(pushed.len() >= 2, "{pushed:?}");
    client.send("?SUGGEST;");
    let asked = client.until("SUGGEST", Duration::from_secs(30), |_| true);
    let suggestions = asked["suggestions"].as_array().unwrap();
    assert!(!suggestions.is_empty(), "{asked}");
    assert!(
        asked["seen"]["interior_m2"].as_f64().unwrap() > 0.0,
        "{asked}"
    );
    // The interior's coverage, as crews know it from quality maps.
    client.send("?POLL;");
    client.send("?WATCH={\"status\":true};");
    let status = client.until("STATUS", Duration::from_secs(30), |s| {
        s["coverage"].is_object()
    });
    let c = &status["coverage"];
    let share = |k: &str| c[k].as_f64().unwrap();
    assert!(share("ceiling") > 0.0 && share("ceiling") <= 1.0, "{c}");
    assert!(share("both") <= share("ceiling").min(share("floor")), "{c}");
    let page = daemon.page.as_deref().unwrap();
    let reply = common::http::get(page, "/api/suggest");
    assert_eq!(reply.status, 200);
    let body = reply.json();
    assert_eq!(body["suggestions"], asked["suggestions"], "{body}");
    assert!(body.get("class").is_none());
}
