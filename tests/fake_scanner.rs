//! The `fenestra fake-scanner` binary, really started on 127.0.0.1:0:
//! GeoCOM exchanges over a raw socket, and a whole simulated scan through
//! the scanner link.

mod common;

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::time::Duration;

use common::{fixture, path_str};
use fenestra::building::Building;
use fenestra::scanner::geocom::Line;
use fenestra::scanner::link::{self, LinkConfig, LinkCounters, LinkError};
use fenestra::simulate::{Simulation, Truth};

/// The fake scanner as a child process, killed when dropped.
struct Fake {
    child: Child,
    address: String,
}

impl Drop for Fake {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Starts `fenestra fake-scanner` on the hallway building and returns it
/// with what follows `announce` on its first line of output.
fn spawn_fake(extra: &[&str], announce: &str) -> (Child, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_fenestra"))
        .args([
            "fake-scanner",
            "--building",
            path_str(&fixture("buildings/b_hallway.toml")),
            "--points",
            "30000",
        ])
        .args(extra)
        .stdout(Stdio::piped())
        .spawn()
        .expect("fake scanner starts");
    let mut line = String::new();
    BufReader::new(child.stdout.take().expect("stdout"))
        .read_line(&mut line)
        .expect("it says where it is");
    let at = line
        .trim()
        .strip_prefix(announce)
        .unwrap_or_else(|| panic!("expected {announce:?}, got {line:?}"))
        .to_string();
    (child, at)
}

fn start(extra: &[&str]) -> Fake {
    let (child, address) = spawn_fake(extra, "listening on ");
    Fake { child, address }
}

/// Sends one request and reads lines until its reply.
fn ask(stream: &mut TcpStream, request: &str) -> Line {
    stream.write_all(request.as_bytes()).unwrap();
    let mut buf = Vec::new();
    let mut byte = [0u8; 1];
    loop {
        stream.read_exact(&mut byte).unwrap();
        if byte[0] == b'\n' {
            let text = String::from_utf8_lossy(&buf).trim().to_string();
            buf.clear();
            if !text.is_empty() {
                return Line::parse(&text).unwrap();
            }
        } else {
            buf.push(byte[0]);
        }
    }
}

fn values(line: Line) -> Vec<f64> {
    match line {
        Line::Reply {
            rc: 0,
            rc_com: 0,
            values,
            ..
        } => values.iter().map(|v| v.parse().unwrap()).collect(),
        other => panic!("not an OK reply: {other:?}"),
    }
}

#[test]
fn geocom_requests_get_consistent_answers_with_and_without_crc() {
    let fake = start(&[]);
    let mut s = TcpStream::connect(&fake.address).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    // A bare line first, as geocompy probes the link.
    assert!(matches!(
        ask(&mut s, "\n%R1Q,0,0:\r\n"),
        Line::Reply { rc: 0, trid: 0, .. }
    ));
    match ask(&mut s, "%R1Q,5004,2:\r\n") {
        Line::Reply {
            trid: 2, values, ..
        } => assert_eq!(values, vec!["\"FENESTRA-FAKE\"".to_string()]),
        other => panic!("{other:?}"),
    }
    // With a CRC the reply carries one, and a wrong CRC is refused.
    let req = Line::Request {
        rpc: 5003,
        trid: Some(3),
        crc: None,
        params: vec![],
    }
    .encode(true);
    assert!(matches!(
        ask(&mut s, &req),
        Line::Reply {
            crc: Some(true),
            rc: 0,
            ..
        }
    ));
    assert!(matches!(
        ask(&mut s, "%R1Q,5003,4,1:\r\n"),
        Line::Reply { rc_com: 3101, .. }
    ));
    assert!(matches!(
        ask(&mut s, "%R1Q,4242,5:\r\n"),
        Line::Reply { rc_com: 3081, .. }
    ));
    // Point (east, where the setup looks), measure, and the coordinate is
    // station + polar measurement.
    let station = values(ask(&mut s, "%R1Q,2009,6:\r\n"));
    assert!(matches!(
        ask(&mut s, "%R1Q,9027,7:1.6,1.5,0,0,0\r\n"),
        Line::Reply { rc: 0, .. }
    ));
    assert!(matches!(
        ask(&mut s, "%R1Q,2008,8:1,1\r\n"),
        Line::Reply { rc: 0, .. }
    ));
    let mea = values(ask(&mut s, "%R1Q,2108,9:100,1\r\n"));
    assert!((mea[0] - 1.6).abs() < 1e-9, "measured where it points");
    let coord = values(ask(&mut s, "%R1Q,2082,10:100,1\r\n"));
    let (hz, v, d) = (mea[0], mea[1], mea[2]);
    assert!(d > 1.0);
    let e = station[0] + d * v.sin() * hz.sin();
    let n = station[1] + d * v.sin() * hz.cos();
    let h = station[2] + station[3] + d * v.cos();
    assert!(
        (coord[0] - e).abs() < 1e-6 && (coord[1] - n).abs() < 1e-6 && (coord[2] - h).abs() < 1e-6
    );
    // West, behind the setup's field of view, no beam went: angles only.
    assert!(matches!(
        ask(&mut s, "%R1Q,9027,12:4.7,1.5,0,0,0\r\n"),
        Line::Reply { rc: 0, .. }
    ));
    ask(&mut s, "%R1Q,2008,13:1,1\r\n");
    assert!(matches!(
        ask(&mut s, "%R1Q,2108,16:100,1\r\n"),
        Line::Reply { rc: 1285, .. }
    ));
    // Setting the station while a distance is valid is refused, as on an instrument.
    ask(&mut s, "%R1Q,9027,14:1.6,1.5,0,0,0\r\n");
    ask(&mut s, "%R1Q,2008,15:1,1\r\n");
    assert!(matches!(
        ask(&mut s, "%R1Q,2010,11:1,2,3,1.5\r\n"),
        Line::Reply { rc: 1293, .. }
    ));
    assert!(matches!(ask(&mut s, "c\r\n"), Line::AbortAnswer));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_link_brings_in_the_whole_simulated_scan_through_faults() {
    let fake = start(&[
        "--drop",
        "0.02",
        "--garbage",
        "0.05",
        "--close-after",
        "40",
        "--points-per-frame",
        "256",
    ]);
    // The same simulation in this process: how many returns to expect.
    let mut sim = Simulation::new(
        Building::load(&fixture("buildings/b_hallway.toml")).unwrap(),
        1,
    );
    sim.aim_for_points(30_000);
    let truth = Truth::of(&sim, &sim.run());
    let (tx, mut rx) = tokio::sync::mpsc::channel(64);
    let counters = Arc::new(LinkCounters::default());
    let link = tokio::spawn(link::run(
        LinkConfig::new(fake.address.clone()),
        tx,
        counters.clone(),
    ));
    let mut got = 0u64;
    let count = async {
        while let Some(b) = rx.recv().await {
            got += b.points.len() as u64;
        }
    };
    tokio::time::timeout(Duration::from_secs(60), count)
        .await
        .expect("the scan ends");
    assert_eq!(link.await.unwrap().unwrap(), 1);
    assert_eq!(got, truth.points);
    assert!(
        counters
            .reconnects
            .load(std::sync::atomic::Ordering::Relaxed)
            >= 1
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_plain_geocom_instrument_is_named_as_such() {
    let fake = start(&["--plain"]);
    let (tx, _rx) = tokio::sync::mpsc::channel(4);
    let err = link::run(
        LinkConfig::new(fake.address.clone()),
        tx,
        Arc::new(LinkCounters::default()),
    )
    .await
    .unwrap_err();
    assert!(matches!(err, LinkError::NoExtension { .. }), "{err}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_unreachable_scanner_is_a_clear_error() {
    // A port held bound but never listened on: connections are refused,
    // and no parallel test can take it meanwhile.
    let held = tokio::net::TcpSocket::new_v4().unwrap();
    held.bind("127.0.0.1:0".parse().unwrap()).unwrap();
    let port = held.local_addr().unwrap().port();
    let mut config = LinkConfig::new(format!("127.0.0.1:{port}"));
    config.max_attempts = 3;
    config.max_backoff = Duration::from_millis(100);
    let (tx, _rx) = tokio::sync::mpsc::channel(4);
    let err = link::run(config, tx, Arc::new(LinkCounters::default()))
        .await
        .unwrap_err();
    assert!(
        err.to_string().contains("unreachable after 3 attempts"),
        "{err}"
    );
}

/// geocompy, a real GeoCOM client, completes its handshake with the fake
/// scanner and gets consistent answers, over TCP and over the pty,
/// checksums off and on.
#[test]
fn geocompy_talks_to_the_fake_scanner_over_tcp_and_serial() {
    if std::env::var_os("FENESTRA_SKIP_INTEROP").is_some() {
        eprintln!("FENESTRA_SKIP_INTEROP is set: geocompy not checked");
        return;
    }
    let python = std::env::var_os("FENESTRA_PYTHON")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| common::repo().join(".venv/bin/python"));
    assert!(
        python.exists(),
        "{} not found: run scripts/test",
        python.display()
    );
    let fake = start(&[]);
    let (host, port) = fake.address.rsplit_once(':').unwrap();
    let (mut pty_child, pty_path) = start_pty();
    let cases = [
        vec!["tcp", host, port, "0"],
        vec!["tcp", host, port, "1"],
        vec!["serial", pty_path.as_str(), "0"],
        vec!["serial", pty_path.as_str(), "1"],
    ];
    for args in cases {
        let checksum = args[args.len() - 1];
        let out = Command::new(&python)
            .arg(common::repo().join("tests/interop/geocom_client.py"))
            .args(&args)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "checksum {checksum}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["name"], "FENESTRA-FAKE");
        let f = |k: &str| v[k].as_f64().unwrap();
        let st: Vec<f64> = v["station"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let c: Vec<f64> = v["coordinate"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let (hz, vv, d) = (f("hz"), f("v"), f("distance"));
        assert!((hz - 1.6).abs() < 1e-9 && (vv - 1.4).abs() < 1e-9 && d > 0.5);
        let expected = [
            st[0] + d * vv.sin() * hz.sin(),
            st[1] + d * vv.sin() * hz.cos(),
            st[2] + f("hi") + d * vv.cos(),
        ];
        for k in 0..3 {
            // Values travel as decimal text: micrometres.
            assert!((c[k] - expected[k]).abs() < 1e-5, "{c:?} vs {expected:?}");
        }
    }
    let _ = pty_child.kill();
    let _ = pty_child.wait();
}

/// The fake scanner on a pseudo-terminal, as `fenestra fake-scanner --pty`
/// prints it: the link over the serial path brings the whole scan in.
fn start_pty() -> (Child, String) {
    spawn_fake(&["--pty"], "serial on ")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_link_scans_over_a_pty_serial_line() {
    let (mut child, path) = start_pty();
    let mut sim = Simulation::new(
        Building::load(&fixture("buildings/b_hallway.toml")).unwrap(),
        1,
    );
    sim.aim_for_points(30_000);
    let truth = Truth::of(&sim, &sim.run());
    let (tx, mut rx) = tokio::sync::mpsc::channel(64);
    let link = tokio::spawn(link::run(
        LinkConfig::new(format!("serial://{path}?baud=115200")),
        tx,
        Arc::new(LinkCounters::default()),
    ));
    let mut got = 0u64;
    let count = async {
        while let Some(b) = rx.recv().await {
            got += b.points.len() as u64;
        }
    };
    let finished = tokio::time::timeout(Duration::from_secs(60), count).await;
    let result = link.await;
    let _ = child.kill();
    let _ = child.wait();
    finished.expect("the scan ends");
    assert_eq!(result.unwrap().unwrap(), 1);
    assert_eq!(got, truth.points);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_scanner_that_never_answers_is_a_clear_error() {
    // Accepts connections and says nothing.
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let address = listener.local_addr().unwrap().to_string();
    let silent = tokio::spawn(async move {
        let mut held = Vec::new();
        while let Ok((s, _)) = listener.accept().await {
            held.push(s);
        }
    });
    let mut config = LinkConfig::new(address);
    config.reply_timeout = Duration::from_millis(200);
    config.max_attempts = 2;
    config.max_backoff = Duration::from_millis(50);
    let (tx, _rx) = tokio::sync::mpsc::channel(4);
    let err = link::run(config, tx, Arc::new(LinkCounters::default()))
        .await
        .unwrap_err();
    silent.abort();
    assert!(
        err.to_string()
            .contains("unreachable after 2 attempts: no reply to RPC 0"),
        "{err}"
    );
}

/// Stopped from the daemon's side, a point-by-point scan measures nothing
/// until started again, then goes on from the next direction: every
/// direction once.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_point_by_point_scan_stops_and_goes_on_where_it_stood() {
    let fake = start(&["--plain"]);
    let mut config = LinkConfig::new(fake.address.clone());
    config.grid = Some(link::Grid {
        hz: [1.3, 1.9],
        v: [1.2, 1.6],
        hz_step: 0.05,
        v_step: 0.05,
    });
    // A channel of one: the link is never more than two columns ahead.
    let (tx, mut rx) = tokio::sync::mpsc::channel(1);
    let (control, control_rx) = tokio::sync::watch::channel(link::Control::Start);
    let counters = Arc::new(LinkCounters::default());
    let link = tokio::spawn(link::run_controlled(
        config,
        tx,
        counters.clone(),
        control_rx,
    ));
    let mut points = Vec::new();
    for _ in 0..3 {
        points.extend(rx.recv().await.unwrap().points);
    }
    control.send_replace(link::Control::Stop);
    // At most the column queued and the one waiting to be were sent before
    // the stop took hold.
    let mut late = 0;
    while let Ok(Some(b)) = tokio::time::timeout(Duration::from_millis(1500), rx.recv()).await {
        late += 1;
        points.extend(b.points);
    }
    assert!(late <= 2, "{late} columns after the stop");
    assert_eq!(counters.state(), link::LinkState::Stopped);
    control.send_replace(link::Control::Start);
    while let Some(b) = rx.recv().await {
        points.extend(b.points);
    }
    assert_eq!(link.await.unwrap().unwrap(), 1);
    assert_eq!(points.len(), 13 * 9, "every direction once");
}

/// Directions up at the sky answer TMC_DIST_ERROR: missing returns, and
/// the scan goes on over the rest of its grid.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_direction_without_a_target_is_a_missing_return_not_a_failure() {
    let fake = start(&["--plain"]);
    let mut config = LinkConfig::new(fake.address.clone());
    // Zenith angles from near straight up to the horizon.
    config.grid = Some(link::Grid {
        hz: [1.3, 1.9],
        v: [0.05, 1.55],
        hz_step: 0.1,
        v_step: 0.25,
    });
    let (tx, mut rx) = tokio::sync::mpsc::channel(64);
    let link = tokio::spawn(link::run(config, tx, Arc::new(LinkCounters::default())));
    let (mut columns, mut points) = (0, 0);
    while let Some(b) = rx.recv().await {
        columns += 1;
        points += b.points.len();
    }
    assert_eq!(link.await.unwrap().unwrap(), 1);
    assert_eq!(columns, 7, "every column delivered");
    assert!(
        points > 0 && points < 7 * 7,
        "{points} of 49 directions hit"
    );
}

/// A grid that cannot be scanned is refused before the instrument turns.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_grid_with_no_step_is_refused() {
    let fake = start(&["--plain"]);
    let mut config = LinkConfig::new(fake.address.clone());
    config.grid = Some(link::Grid {
        hz: [1.3, 1.9],
        v: [1.2, 1.6],
        hz_step: 0.0,
        v_step: 0.05,
    });
    let (tx, mut rx) = tokio::sync::mpsc::channel(64);
    let link = tokio::spawn(link::run(config, tx, Arc::new(LinkCounters::default())));
    assert!(rx.recv().await.is_none(), "no batch");
    let err = link.await.unwrap().unwrap_err();
    assert!(matches!(err, link::LinkError::InvalidGrid), "{err}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_plain_geocom_instrument_is_scanned_point_by_point_on_a_grid() {
    let fake = start(&["--plain"]);
    let grid = link::Grid {
        hz: [1.3, 1.9],
        v: [1.2, 1.6],
        hz_step: 0.05,
        v_step: 0.05,
    };
    let mut config = LinkConfig::new(fake.address.clone());
    config.grid = Some(grid);
    let (tx, mut rx) = tokio::sync::mpsc::channel(64);
    let link = tokio::spawn(link::run(config, tx, Arc::new(LinkCounters::default())));
    let (mut columns, mut points) = (0, Vec::new());
    while let Some(b) = rx.recv().await {
        columns += 1;
        points.extend(b.points);
    }
    assert_eq!(link.await.unwrap().unwrap(), 1);
    // 13 columns of 9 directions; every direction looked at hits something.
    assert_eq!(columns, 13);
    assert_eq!(points.len(), 13 * 9);
    assert!(
        points
            .iter()
            .all(|p| p.x.is_finite() && p.z > -1.0 && p.z < 10.0)
    );
}
