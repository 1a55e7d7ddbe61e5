//! Who gets in: a daemon on loopback answers only requests that name it
//! and only its own page's state-changing requests; no client, idle or
//! slow, can hold a connection it is not using. Real daemons on
//! 127.0.0.1:0, spoken to over raw sockets.

mod common;

use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

use common::http::{get, request};
use common::process::Process;

fn config(dir: &std::path::Path, text: &str) -> String {
    let path = dir.join("fenestra.toml");
    std::fs::write(&path, text).unwrap();
    common::path_str(&path).to_string()
}

fn authority(page: &str) -> String {
    page.trim_start_matches("http://")
        .trim_end_matches('/')
        .to_string()
}

/// Whether the server closes `s` within `limit` (reading whatever it sends).
fn closed_within(s: &mut TcpStream, limit: Duration) -> bool {
    s.set_read_timeout(Some(limit)).unwrap();
    common::process::closed_within(s, limit)
}

#[test]
fn a_page_of_another_site_cannot_stop_the_scanner_or_open_the_websocket() {
    let (_scanner, at) =
        Process::fake_scanner("a_office", &["--points", "200000", "--rate", "20000"]);
    let (daemon, _) = Process::serve(&at, &[]);
    let page = daemon.page.clone().unwrap();
    let origin = |o: &str| format!("Origin: {o}");
    let r = request(
        &page,
        "POST",
        "/api/scanner/stop",
        None,
        &[&origin("http://attacker.example")],
    );
    assert_eq!(r.status, 403, "{}", String::from_utf8_lossy(&r.body));
    let r = request(&page, "POST", "/api/scanner/stop", None, &[&origin("null")]);
    assert_eq!(r.status, 403);
    assert_eq!(
        get(&page, "/api/scanner").json()["action"],
        "start",
        "still scanning"
    );

    let ws = page.replace("http://", "ws://") + "ws";
    let mut upgrade =
        tungstenite::client::IntoClientRequest::into_client_request(ws.as_str()).unwrap();
    upgrade
        .headers_mut()
        .insert("Origin", "http://attacker.example".parse().unwrap());
    match tungstenite::connect(upgrade) {
        Err(tungstenite::Error::Http(resp)) => assert_eq!(resp.status(), 403),
        other => panic!("a cross-site WebSocket: {:?}", other.map(|_| ())),
    }
    // The daemon's own page may.
    let own = format!("http://{}", authority(&page));
    let r = request(&page, "POST", "/api/scanner/stop", None, &[&origin(&own)]);
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
}

#[test]
fn a_request_under_another_name_is_misdirected() {
    let (_scanner, at) = Process::fake_scanner("b_hallway", &["--points", "30000"]);
    let dir = tempfile::tempdir().unwrap();
    let conf = config(dir.path(), "[http]\nallowed_hosts = [\"laptop.site\"]\n");
    let (daemon, _) = Process::serve(&at, &["--config", &conf]);
    let page = daemon.page.clone().unwrap();
    let port = authority(&page).rsplit(':').next().unwrap().to_string();
    let with_host = |h: &str| {
        let head = format!("GET /api/plan HTTP/1.1\r\nHost: {h}\r\nConnection: close\r\n\r\n");
        let mut s = TcpStream::connect(authority(&page)).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
        s.write_all(head.as_bytes()).unwrap();
        let mut out = String::new();
        let _ = s.read_to_string(&mut out);
        out
    };
    // DNS rebinding: a name that resolves here but is not ours.
    let rebound = with_host(&format!("attacker.example:{port}"));
    assert!(rebound.starts_with("HTTP/1.1 421"), "{rebound}");
    for ours in [
        format!("127.0.0.1:{port}"),
        format!("localhost:{port}"),
        "laptop.site".into(),
    ] {
        let r = with_host(&ours);
        assert!(r.starts_with("HTTP/1.1 200"), "{ours}: {r}");
    }
}

#[test]
fn slow_and_idle_http_connections_are_closed_and_the_cap_holds() {
    let (_scanner, at) = Process::fake_scanner("b_hallway", &["--points", "30000"]);
    let dir = tempfile::tempdir().unwrap();
    let conf = config(
        dir.path(),
        "[http]\nheader_timeout_ms = 1000\nmax_connections = 2\n",
    );
    let (daemon, _) = Process::serve(&at, &["--config", &conf]);
    let page = daemon.page.clone().unwrap();
    // Slowloris: half a request head, then nothing.
    let mut slow = TcpStream::connect(authority(&page)).unwrap();
    slow.write_all(b"GET /api/plan HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: ")
        .unwrap();
    let mut idle = TcpStream::connect(authority(&page)).unwrap();
    // Both slots are taken; a real client waits at most the header timeout.
    let start = Instant::now();
    assert_eq!(get(&page, "/api/status").status, 200);
    assert!(start.elapsed() < Duration::from_secs(20));
    assert!(
        closed_within(&mut slow, Duration::from_secs(10)),
        "half a head"
    );
    assert!(
        closed_within(&mut idle, Duration::from_secs(10)),
        "nothing sent"
    );
}

#[test]
fn a_stalled_page_is_dropped_like_a_stalled_client() {
    let dir = tempfile::tempdir().unwrap();
    let conf = config(
        dir.path(),
        "[clients]\nwrite_timeout_ms = 2000\nsend_buffer_bytes = 4096\nstatus_interval_ms = 100\n",
    );
    let (_scanner, at) =
        Process::fake_scanner("a_office", &["--points", "300000", "--rate", "150000"]);
    let (daemon, address) = Process::serve(&at, &["--config", &conf]);
    let page = authority(&daemon.page.clone().unwrap());
    let stream = common::process::stream_with_window(&page, 4096);
    let (mut ws, _) = tungstenite::client(format!("ws://{page}/ws"), stream).unwrap();
    let watch = "?WATCH={\"plan\":true,\"status\":true};";
    ws.send(tungstenite::Message::Text(watch.into())).unwrap();
    // It never reads again. The scan goes on for everyone else...
    common::process::Client::connect(&address).complete_plan();
    // ...and the page's connection ends: its bridge did not outlive it.
    assert!(closed_within(ws.get_mut(), Duration::from_secs(30)));
}
