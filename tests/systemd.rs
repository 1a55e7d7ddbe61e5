//! `fenestra serve` under systemd's notification protocol: a real
//! datagram socket stands in for systemd, as `$NOTIFY_SOCKET`.

mod common;

use std::os::unix::net::UnixDatagram;
use std::time::{Duration, Instant};

use common::path_str;
use common::process::Process;

#[test]
fn the_daemon_tells_systemd_ready_status_and_watchdog() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("notify");
    let systemd = UnixDatagram::bind(&path).unwrap();
    systemd
        .set_read_timeout(Some(Duration::from_secs(10)))
        .unwrap();
    let (_scanner, at) =
        Process::fake_scanner("b_hallway", &["--points", "50000", "--rate", "50000"]);
    let scanner = format!("tcp://{at}");
    let (_daemon, _) = Process::start_with_env(
        &[
            "serve",
            "--scanner",
            &scanner,
            "--listen",
            "127.0.0.1:0",
            "--http",
            "",
        ],
        &[
            ("NOTIFY_SOCKET", path_str(&path)),
            ("WATCHDOG_USEC", "400000"),
        ],
        &["client protocol on "],
    );
    let mut seen: Vec<String> = Vec::new();
    let start = Instant::now();
    let mut buf = [0u8; 4096];
    let has = |seen: &[String], p: &str| seen.iter().any(|m| m.starts_with(p));
    while !(has(&seen, "READY=1")
        && has(&seen, "STATUS=")
        && seen.iter().filter(|m| *m == "WATCHDOG=1").count() >= 3)
    {
        assert!(start.elapsed() < Duration::from_secs(20), "only {seen:?}");
        let n = systemd.recv(&mut buf).expect("a notification in time");
        seen.push(String::from_utf8_lossy(&buf[..n]).into_owned());
    }
    assert_eq!(
        seen.iter().position(|m| m == "READY=1").map(|_| ()),
        Some(())
    );
    let status = seen.iter().find(|m| m.starts_with("STATUS=")).unwrap();
    assert!(
        status.contains("points/s") && status.contains("scanner"),
        "{status}"
    );
}
