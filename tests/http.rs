//! The daemon's HTTP API and WebSocket (protocol/http.md), really started
//! on 127.0.0.1:0 with a fake scanner, spoken to over real sockets.

mod common;

use std::time::Duration;

use common::http::get;
use common::process::{Client, Process};
use serde_json::Value;

/// A daemon with a finished scan of the hallway.
fn finished() -> (Process, Process, String, Value) {
    let (scanner, at) = Process::fake_scanner("b_hallway", &["--points", "60000"]);
    let (daemon, address) = Process::serve(&at, &[]);
    let plan = Client::connect(&address).complete_plan();
    let page = daemon.page.clone().unwrap();
    // STATUS is refreshed four times a second: wait for it to catch up.
    let start = std::time::Instant::now();
    while get(&page, "/api/status").json()["scanner"] != "finished" {
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "status never says finished"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    (scanner, daemon, page, plan)
}

#[test]
fn every_endpoint_serves_the_current_plan() {
    let (_s, _d, page, plan) = finished();
    let version = plan["version"].as_u64().unwrap().to_string();

    let r = get(&page, "/api/plan");
    assert_eq!(r.status, 200);
    assert!(
        r.headers
            .to_ascii_lowercase()
            .contains(&format!("x-plan-version: {version}"))
    );
    let json: Value = serde_json::from_slice(&r.body).unwrap();
    assert_eq!(
        json, plan["plan"],
        "the same JSON as the client protocol and `fenestra fit`"
    );

    let svg = get(&page, "/api/plan.svg?story=0");
    assert_eq!(svg.status, 200);
    assert!(String::from_utf8_lossy(&svg.body).contains("<svg"));
    let png = get(&page, "/api/plan.png?story=0");
    assert_eq!(png.status, 200);
    assert_eq!(&png.body[..8], b"\x89PNG\r\n\x1a\n");
    let geo: Value = serde_json::from_slice(&get(&page, "/api/plan.geojson").body).unwrap();
    assert_eq!(geo["type"], "FeatureCollection");
    let dxf = get(&page, "/api/plan.dxf");
    assert_eq!(dxf.status, 200);
    assert!(String::from_utf8_lossy(&dxf.body).contains("LINE"));
    let ifc = get(&page, "/api/plan.ifc");
    assert_eq!(ifc.status, 200);
    let ifc = String::from_utf8_lossy(&ifc.body).into_owned();
    assert!(ifc.starts_with("ISO-10303-21;") && ifc.contains("FILE_SCHEMA(('IFC4'));"));
    let rooms = plan["plan"]["rooms"].as_array().unwrap().len();
    assert_eq!(ifc.matches("=IFCSPACE(").count(), rooms);
    let stories = plan["plan"]["stories"].as_array().unwrap().len();
    assert_eq!(ifc.matches("=IFCBUILDINGSTOREY(").count(), stories);

    let status: Value = serde_json::from_slice(&get(&page, "/api/status").body).unwrap();
    assert_eq!(status["points_stored"], plan["plan"]["points"]["total"]);

    // Coverage: per story, points per cell of a grid over the plan.
    let cov = get(&page, "/api/coverage");
    assert_eq!(cov.status, 200);
    let cov = cov.json();
    let total = plan["plan"]["points"]["total"].as_u64().unwrap();
    let stories = cov["stories"].as_array().unwrap();
    assert_eq!(
        stories.len(),
        plan["plan"]["stories"].as_array().unwrap().len()
    );
    let extent: Vec<f64> = plan["plan"]["extent"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let mut counted = 0;
    for g in stories {
        let counts: Vec<u64> = g["counts"]
            .as_array()
            .unwrap()
            .iter()
            .map(|n| n.as_u64().unwrap())
            .collect();
        let (columns, rows) = (g["columns"].as_u64().unwrap(), g["rows"].as_u64().unwrap());
        assert_eq!(counts.len() as u64, columns * rows);
        assert_eq!(counts.iter().max().copied(), g["max"].as_u64());
        counted += counts.iter().sum::<u64>();
        // Every cell with points lies within the plan's extent.
        let (cell, o) = (g["cell"].as_f64().unwrap(), &g["origin"]);
        let (x0, y0) = (o[0].as_f64().unwrap(), o[1].as_f64().unwrap());
        for (k, _) in counts.iter().enumerate().filter(|(_, n)| **n > 0) {
            let (c, r) = ((k as u64 % columns) as f64, (k as u64 / columns) as f64);
            let (x, y) = (x0 + (c + 0.5) * cell, y0 + (r + 0.5) * cell);
            assert!(
                x >= extent[0] - cell
                    && x <= extent[2] + cell
                    && y >= extent[1] - cell
                    && y <= extent[3] + cell,
                "cell ({x}, {y}) outside {extent:?}"
            );
        }
    }
    assert!(
        counted <= total && counted * 2 >= total,
        "most stored points are between a floor and a ceiling: {counted} of {total}"
    );

    let missing = get(&page, "/api/plan.svg?story=7");
    assert_eq!(missing.status, 404);
    assert!(String::from_utf8_lossy(&missing.body).contains("no story 7"));
    assert_eq!(get(&page, "/nothing-here").status, 404);

    let html = get(&page, "/");
    assert_eq!(html.status, 200);
    assert!(String::from_utf8_lossy(&html.body).contains("/app.js"));
    assert_eq!(get(&page, "/app.js").status, 200);
}

/// The Prometheus text format's rules: HELP and TYPE before a family's
/// samples, names and labels well formed, values numbers, histogram
/// buckets cumulative and ending in +Inf equal to _count.
#[test]
fn metrics_are_prometheus_text() {
    let (_s, _d, page, _) = finished();
    let r = get(&page, "/metrics");
    assert_eq!(r.status, 200);
    assert!(
        r.headers.contains("text/plain; version=0.0.4"),
        "{}",
        r.headers
    );
    let text = String::from_utf8(r.body).unwrap();
    let mut typed = std::collections::HashMap::new();
    let mut buckets: std::collections::HashMap<String, Vec<f64>> = Default::default();
    let mut counts: std::collections::HashMap<String, f64> = Default::default();
    for line in text.lines() {
        if let Some(rest) = line.strip_prefix("# TYPE ") {
            let (name, kind) = rest.split_once(' ').unwrap();
            assert!(["counter", "gauge", "histogram"].contains(&kind), "{line}");
            typed.insert(name.to_string(), kind.to_string());
            continue;
        }
        if line.starts_with("# HELP ") {
            continue;
        }
        let (series, value) = line.rsplit_once(' ').unwrap();
        let value: f64 = value.parse().unwrap_or_else(|_| panic!("a number: {line}"));
        let name = series.split('{').next().unwrap();
        assert!(
            name.chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == ':'),
            "{line}"
        );
        let family = ["_bucket", "_sum", "_count"]
            .iter()
            .find_map(|s| {
                name.strip_suffix(s)
                    .filter(|f| typed.get(*f).is_some_and(|k| k == "histogram"))
            })
            .unwrap_or(name);
        assert!(typed.contains_key(family), "no TYPE before {line}");
        if let Some(h) = name.strip_suffix("_bucket") {
            buckets.entry(h.to_string()).or_default().push(value);
        }
        if let Some(h) = name.strip_suffix("_count") {
            counts.insert(h.to_string(), value);
        }
        if name == "fenestra_points_received_total" {
            assert!(value > 0.0);
        }
    }
    for (h, b) in &buckets {
        assert!(b.windows(2).all(|w| w[0] <= w[1]), "{h} cumulative: {b:?}");
        assert_eq!(b.last(), counts.get(h), "{h}: +Inf is the count");
    }
    // Refits were timed, and so was each batch until a plan held it.
    for h in [
        "fenestra_refit_duration_seconds",
        "fenestra_plan_latency_seconds",
    ] {
        assert!(counts.get(h).is_some_and(|n| *n >= 1.0), "{h}: {counts:?}");
    }
}

#[test]
fn the_websocket_speaks_the_client_protocol() {
    let (_s, _d, page, plan) = finished();
    let url = page.replace("http://", "ws://") + "ws";
    let (mut ws, _) = tungstenite::connect(url).unwrap();
    let text = |ws: &mut tungstenite::WebSocket<_>| -> Value {
        loop {
            if let tungstenite::Message::Text(t) = ws.read().unwrap() {
                return serde_json::from_str(&t).unwrap();
            }
        }
    };
    assert_eq!(text(&mut ws)["class"], "VERSION");
    ws.send(tungstenite::Message::Text("?POLL;".into()))
        .unwrap();
    let m = text(&mut ws);
    assert_eq!(m["class"], "PLAN");
    assert_eq!(m["plan"], plan["plan"]);
    ws.send(tungstenite::Message::Text("?NOPE;".into()))
        .unwrap();
    assert_eq!(text(&mut ws)["class"], "ERROR");
    ws.send(tungstenite::Message::Text(
        "?WATCH={\"plan\":false,\"coverage\":true};".into(),
    ))
    .unwrap();
    assert_eq!(text(&mut ws)["class"], "WATCH");
    // STATUS follows, at least once a second, until the link is seen done;
    // COVERAGE once (it does not change after the scan).
    let mut coverage = 0;
    for _ in 0..10 {
        let mut m = text(&mut ws);
        if m["class"] == "COVERAGE" {
            coverage += 1;
            let api = get(&page, "/api/coverage").json();
            assert_eq!(m["stories"], api["stories"], "the same as /api/coverage");
            m = text(&mut ws);
        }
        assert_eq!(m["class"], "STATUS");
        assert!(coverage <= 1, "COVERAGE only when it changed");
        if m["scanner"] == "finished" {
            assert_eq!(m["points_stored"], plan["plan"]["points"]["total"]);
            return;
        }
    }
    panic!("no STATUS saying the scan finished");
}
