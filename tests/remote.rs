//! Remote access (protocol/http.md, protocol/client.md): a daemon really
//! listening on 0.0.0.0 (spoken to through 127.0.0.1) asks every client
//! for a token, tells watching from control, and refuses oversized
//! requests and one client too many with reasons. The scanner is stopped
//! and started again from a client, and loses nothing.

mod common;

use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

use common::http::{get, request};
use common::process::{Client, Process};

/// A daemon on 0.0.0.0 (both listeners) with a fresh state directory:
/// its client address and page through loopback, and the two tokens it
/// printed.
struct Remote {
    _scanner: Process,
    _daemon: Process,
    client: String,
    page: String,
    watch: String,
    control: String,
    /// What the daemon said on stdout.
    announced: Vec<String>,
}

fn through_loopback(announced: &str) -> String {
    announced.replace("0.0.0.0", "127.0.0.1")
}

fn remote(state: &std::path::Path) -> Remote {
    remote_with(state, &[])
}

/// `remote` with more `fenestra serve` arguments.
fn remote_with(state: &std::path::Path, extra: &[&str]) -> Remote {
    let (scanner, at) = Process::fake_scanner("b_hallway", &["--points", "60000"]);
    let mut args = vec!["--state-dir", common::path_str(state)];
    args.extend_from_slice(extra);
    let (daemon, at) = Process::serve_on(
        &at,
        "0.0.0.0:0",
        "0.0.0.0:0",
        &args,
        &[
            "client protocol on ",
            "page on ",
            "watch token in ",
            "control token in ",
        ],
    );
    let token = |path: &str| std::fs::read_to_string(path).unwrap().trim().to_string();
    let mut announced = at.clone();
    announced.extend(daemon.lines.try_iter());
    Remote {
        announced,
        _scanner: scanner,
        _daemon: daemon,
        client: through_loopback(&at[0]),
        page: through_loopback(&at[1]),
        watch: token(&at[2]),
        control: token(&at[3]),
    }
}

fn bearer(token: &str) -> String {
    format!("Authorization: Bearer {token}")
}

fn with_token(base: &str, path: &str, token: &str) -> common::http::Reply {
    request(base, "GET", path, None, &[&bearer(token)])
}

fn text(r: &common::http::Reply) -> String {
    String::from_utf8_lossy(&r.body).into_owned()
}

#[test]
fn beyond_loopback_every_request_needs_a_token() {
    let state = tempfile::tempdir().unwrap();
    let r = remote(state.path());
    assert_eq!(r.watch.len(), 64, "a generated token: {}", r.watch);
    // Not on stdout, which a service's log keeps: only where they are.
    assert!(
        r.announced
            .iter()
            .all(|l| !l.contains(&r.watch) && !l.contains(&r.control))
    );
    assert_ne!(r.watch, r.control);

    let data = [
        "/api/plan",
        "/api/plan.svg",
        "/api/plan.png",
        "/api/plan.geojson",
        "/api/plan.dxf",
        "/api/plan.ifc",
        "/api/coverage",
        "/api/status",
        "/api/access",
        "/api/scanner",
        "/metrics",
        "/ws",
    ];
    for path in data {
        let refused = get(&r.page, path);
        assert_eq!(refused.status, 401, "{path} without a token");
        assert!(
            refused
                .headers
                .to_ascii_lowercase()
                .contains("www-authenticate: bearer"),
            "{path}: {}",
            refused.headers
        );
        assert!(
            text(&refused).starts_with("a token is required") && refused.body.len() < 120,
            "{path}: a reason and nothing else: {}",
            text(&refused)
        );
        let wrong = with_token(&r.page, path, "not-the-token");
        assert_eq!(wrong.status, 401, "{path} with a wrong token");
        assert!(text(&wrong).starts_with("wrong token"));
    }
    // The page itself loads, to ask for the token.
    assert_eq!(get(&r.page, "/").status, 200);
    assert_eq!(get(&r.page, "/app.js").status, 200);

    // Either token reads; in the header or, for links and the WebSocket,
    // in the query.
    for token in [&r.watch, &r.control] {
        let plan = with_token(&r.page, "/api/plan", token);
        assert_eq!(plan.status, 200);
        assert!(plan.json()["walls"].is_array());
    }
    // The scheme in any case (RFC 9110).
    let lower = request(
        &r.page,
        "GET",
        "/api/plan",
        None,
        &[&format!("Authorization: bEaReR {}", r.watch)],
    );
    assert_eq!(lower.status, 200);
    let q = get(&r.page, &format!("/api/status?token={}", r.watch));
    assert_eq!(q.status, 200);
    assert_eq!(
        with_token(&r.page, "/api/access", &r.watch).json()["access"],
        "watch"
    );
    assert_eq!(
        with_token(&r.page, "/api/access", &r.control).json()["access"],
        "control"
    );
    let ws = r.page.replace("http://", "ws://") + "ws";
    match tungstenite::connect(ws.as_str()) {
        Err(tungstenite::Error::Http(resp)) => assert_eq!(resp.status(), 401),
        other => panic!("a WebSocket without a token: {:?}", other.map(|_| ())),
    }
    let (mut socket, _) = tungstenite::connect(format!("{ws}?token={}", r.watch)).unwrap();
    assert!(
        matches!(socket.read().unwrap(), tungstenite::Message::Text(t) if t.contains("VERSION"))
    );

    // Only the control token controls.
    let stop = |token: &str| {
        request(
            &r.page,
            "POST",
            "/api/scanner/stop",
            None,
            &[&bearer(token)],
        )
    };
    let refused = stop(&r.watch);
    assert_eq!(refused.status, 403);
    assert!(text(&refused).contains("only watch"));

    // The token files are the owner's alone.
    use std::os::unix::fs::PermissionsExt;
    for file in ["watch-token", "control-token"] {
        let meta = std::fs::metadata(state.path().join(file)).unwrap();
        assert_eq!(meta.permissions().mode() & 0o777, 0o600, "{file}");
    }
}

#[test]
fn tcp_clients_show_their_token_in_watch() {
    let state = tempfile::tempdir().unwrap();
    let r = remote(state.path());
    let mut c = Client::connect(&r.client);
    assert_eq!(c.next().unwrap()["class"], "VERSION");
    for command in ["?POLL;", "?DEVICES;", "?WATCH;", "?SCANNER;"] {
        c.send(command);
        let m = c.next().unwrap();
        assert_eq!(
            (m["class"].as_str(), m["code"].as_u64()),
            (Some("ERROR"), Some(401)),
            "{command}: {m}"
        );
        assert!(m["message"].as_str().unwrap().contains("token"));
    }
    c.send("?WATCH={\"token\":\"guess\"};");
    let m = c.next().unwrap();
    assert_eq!(
        (m["code"].as_u64(), m["message"].as_str()),
        (Some(401), Some("wrong token"))
    );

    c.send(&format!("?WATCH={{\"token\":\"{}\"}};", r.watch));
    let m = c.next().unwrap();
    assert_eq!(m["class"], "WATCH");
    assert!(!m.to_string().contains(&r.watch), "the token is not echoed");
    assert_eq!(c.next().unwrap()["class"], "PLAN");
    c.send("?SCANNER={\"action\":\"stop\"};");
    let m = c.until("ERROR", Duration::from_secs(10), |_| true);
    assert_eq!(m["code"], 403);
    c.send("?SCANNER;");
    let m = c.until("SCANNER", Duration::from_secs(10), |_| true);
    assert_eq!(m["action"], "start", "nothing was stopped");

    // The terminal client: refused with the reason, then let in.
    let out = common::fenestra(&["watch", &r.client, "--once"]);
    assert!(!out.status.success());
    assert!(
        common::stderr(&out).contains("needs a token"),
        "{}",
        common::stderr(&out)
    );
    let out = common::fenestra(&["watch", &r.client, "--once", "--token", &r.watch]);
    assert!(out.status.success(), "{}", common::stderr(&out));
    assert!(String::from_utf8_lossy(&out.stdout).contains("walls"));
}

#[test]
fn tokens_are_printed_once_and_kept() {
    let state = tempfile::tempdir().unwrap();
    let first = remote(state.path());
    let (watch, control) = (first.watch.clone(), first.control.clone());
    drop(first);
    let (_scanner, at) = Process::fake_scanner("b_hallway", &["--points", "20000"]);
    let (mut daemon, at) = Process::serve_on(
        &at,
        "0.0.0.0:0",
        "0.0.0.0:0",
        &["--state-dir", common::path_str(state.path())],
        &["page on ", "beyond loopback a token is needed"],
    );
    let page = through_loopback(&at[0]);
    assert_eq!(
        with_token(&page, "/api/access", &watch).json()["access"],
        "watch"
    );
    assert_eq!(
        with_token(&page, "/api/access", &control).json()["access"],
        "control"
    );
    daemon.kill();
    let rest: Vec<String> =
        std::iter::from_fn(|| daemon.lines.recv_timeout(Duration::from_secs(10)).ok()).collect();
    assert!(
        !rest
            .iter()
            .any(|l| l.contains(&watch) || l.contains(&control)),
        "printed again: {rest:?}"
    );
}

/// Points a daemon stores of a whole scan, never stopped.
fn stored_by_a_whole_scan(building: &str, points: &str) -> u64 {
    let (_scanner, at) = Process::fake_scanner(building, &["--points", points]);
    let (_daemon, address) = Process::serve(&at, &[]);
    let plan = Client::connect(&address).complete_plan();
    plan["plan"]["points"]["total"].as_u64().unwrap()
}

#[test]
fn the_scanner_stops_and_starts_again_losing_nothing() {
    let (_scanner, at) =
        Process::fake_scanner("a_office", &["--points", "200000", "--rate", "40000"]);
    let (daemon, address) = Process::serve(&at, &[]);
    let page = daemon.page.clone().unwrap();
    let mut c = Client::connect(&address);
    c.send("?WATCH={\"plan\":false,\"status\":true};");
    c.until("STATUS", Duration::from_secs(30), |s| {
        s["points_received"].as_u64() > Some(20_000)
    });
    c.send("?SCANNER={\"action\":\"stop\"};");
    let m = c.until("SCANNER", Duration::from_secs(10), |_| true);
    assert_eq!(m["action"], "stop");
    let stopped = c.until("STATUS", Duration::from_secs(30), |s| {
        s["scanner"] == "stopped"
    });
    // Held: nothing more arrives while stopped.
    let held = c.until("STATUS", Duration::from_secs(10), |s| {
        s["uptime_seconds"].as_f64() > stopped["uptime_seconds"].as_f64().map(|t| t + 1.5)
    });
    assert_eq!(held["scanner"], "stopped");
    assert_eq!(held["points_received"], stopped["points_received"]);
    assert!(
        held["points_received"].as_u64() < Some(200_000),
        "stopped before the end"
    );
    let r = get(&page, "/api/scanner").json();
    assert_eq!(
        (r["action"].as_str(), r["state"].as_str()),
        (Some("stop"), Some("stopped"))
    );

    // Started again over HTTP: the setup is scanned again from its start.
    let r = request(&page, "POST", "/api/scanner/start", None, &[]);
    assert_eq!(r.status, 200, "{}", text(&r));
    assert_eq!(r.json()["action"], "start");
    let plan = c.complete_plan();
    let status = c.final_status(&plan);
    assert_eq!(
        plan["plan"]["points"]["total"].as_u64(),
        Some(stored_by_a_whole_scan("a_office", "200000")),
        "every point of the whole scan is stored, once"
    );
    assert!(status["points_received"].as_u64() > held["points_received"].as_u64());
    // A finished scan cannot be started or stopped.
    let r = request(&page, "POST", "/api/scanner/stop", None, &[]);
    assert_eq!(r.status, 409);
    assert!(text(&r).contains("finished"), "{}", text(&r));
}

/// One raw request head, and the status line and body of the answer.
fn raw(page: &str, head: &str) -> (u16, String) {
    let host = page.trim_start_matches("http://").trim_end_matches('/');
    let mut s = TcpStream::connect(host).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    s.write_all(head.as_bytes()).unwrap();
    let mut out = Vec::new();
    let _ = s.read_to_end(&mut out);
    let out = String::from_utf8_lossy(&out).into_owned();
    let status = out
        .split_whitespace()
        .nth(1)
        .unwrap_or("0")
        .parse()
        .unwrap();
    let body = out.split_once("\r\n\r\n").map_or("", |b| b.1).to_string();
    (status, body)
}

#[test]
fn oversized_requests_and_one_client_too_many_are_refused_with_reasons() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("fenestra.toml");
    std::fs::write(
        &config,
        "[clients]\nmax_clients = 2\nmax_request_bytes = 2048\n",
    )
    .unwrap();
    let (_scanner, at) = Process::fake_scanner("b_hallway", &["--points", "20000"]);
    let (daemon, address) = Process::serve(&at, &["--config", common::path_str(&config)]);
    let page = daemon.page.clone().unwrap();

    let long = "x".repeat(3000);
    let (code, body) = raw(
        &page,
        &format!("GET /api/status?{long} HTTP/1.1\r\nHost: a\r\nConnection: close\r\n\r\n"),
    );
    assert_eq!(code, 414);
    assert!(body.contains("at most 2048"), "{body}");
    let (code, body) = raw(
        &page,
        &format!(
            "GET /api/status HTTP/1.1\r\nHost: a\r\nX-Big: {long}\r\nConnection: close\r\n\r\n"
        ),
    );
    assert_eq!(code, 431);
    assert!(
        body.contains("headers of") && body.contains("at most 2048"),
        "{body}"
    );
    let (code, body) = raw(
        &page,
        "POST /api/scanner/stop HTTP/1.1\r\nHost: a\r\nContent-Length: 100000\r\nConnection: close\r\n\r\n",
    );
    assert_eq!(code, 413);
    assert!(body.contains("body of 100000 bytes"), "{body}");
    // The daemon still serves.
    assert_eq!(get(&page, "/api/status").status, 200);

    // Two clients fit; a third is told why, on either transport.
    let ws = page.replace("http://", "ws://") + "ws";
    let (_a, _) = tungstenite::connect(ws.as_str()).unwrap();
    let mut b = Client::connect(&address);
    assert_eq!(b.next().unwrap()["class"], "VERSION");
    let start = Instant::now();
    while get(&page, "/api/status").json()["clients"] != 2 {
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "two clients counted"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    match tungstenite::connect(ws.as_str()) {
        Err(tungstenite::Error::Http(resp)) => {
            assert_eq!(resp.status(), 503);
            let body =
                String::from_utf8_lossy(resp.body().as_deref().unwrap_or_default()).into_owned();
            assert!(body.contains("too many clients (at most 2)"), "{body}");
        }
        other => panic!("a third WebSocket: {:?}", other.map(|_| ())),
    }
    let mut third = Client::connect(&address);
    let m = third.next().unwrap();
    assert_eq!(m["class"], "ERROR");
    assert!(
        m["message"]
            .as_str()
            .unwrap()
            .contains("too many clients (at most 2)")
    );
    assert!(third.next().is_none(), "and closed");
    // The two go on.
    b.send("?POLL;");
    assert_eq!(
        b.until("PLAN", Duration::from_secs(10), |_| true)["class"],
        "PLAN"
    );
}

#[test]
fn idle_connections_without_a_token_cannot_lock_the_crew_out() {
    let state = tempfile::tempdir().unwrap();
    let config = state.path().join("fenestra.toml");
    std::fs::write(
        &config,
        "[clients]\nmax_clients = 4\nmax_pending = 8\ntoken_timeout_ms = 1500\n",
    )
    .unwrap();
    let r = remote_with(state.path(), &["--config", common::path_str(&config)]);
    // More idle connections than there are slots of either kind.
    let mut idle: Vec<Client> = (0..12).map(|_| Client::connect(&r.client)).collect();
    for c in &mut idle {
        assert_eq!(c.next().unwrap()["class"], "VERSION");
    }
    // The tablet with its token still gets in, at once.
    let mut tablet = Client::connect(&r.client);
    assert_eq!(tablet.next().unwrap()["class"], "VERSION");
    tablet.send(&format!("?WATCH={{\"token\":\"{}\"}};", r.watch));
    assert_eq!(tablet.next().unwrap()["class"], "WATCH");
    // The oldest beyond the eight pending made room for newer ones (the
    // tablet's too); the rest are told their time is up. All are closed.
    let why: Vec<String> = idle
        .iter_mut()
        .map(|c| {
            let m = c.next().unwrap();
            assert_eq!(m["code"], 401, "{m}");
            assert!(c.closed_within(Duration::from_secs(20)));
            m["message"].as_str().unwrap().to_string()
        })
        .collect();
    let made_room = why.iter().filter(|m| m.contains("make room")).count();
    let timed_out = why
        .iter()
        .filter(|m| m.starts_with("no token within 2 s"))
        .count();
    assert_eq!((made_room, timed_out), (5, 7), "{why:?}");
    let m = tablet.until("PLAN", Duration::from_secs(10), |_| true);
    assert!(m["plan"]["walls"].is_array());
}
