//! `fenestra bench ingest --external`: the daemon as the field runs it, in
//! processes of its own. A simulated scan is written to a PTX file (kept
//! for the next run), `fenestra fake-scanner --replay` sends it at full
//! speed into `fenestra serve --state-dir` (journal on disk), and a client
//! of the client protocol watches STATUS and the plans until
//! the complete one. Everything is timed from outside: the daemon's
//! uptime at the complete plan, the last point to that plan, the plan
//! latency from the daemon's own `/metrics` histogram, and the daemon's
//! peak resident memory (VmHWM) per stored point.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, anyhow, bail};
use fenestra::daemon::histogram::quantile;
use serde_json::Value;

use crate::cli::Failure;

/// No run takes longer: the bench ends by itself.
const LIMIT: Duration = Duration::from_secs(900);

/// One size's figures.
pub struct Row {
    pub received: u64,
    pub stored: u64,
    /// Daemon start to the complete plan.
    pub complete_at: Duration,
    /// From the first STATUS showing the final count (the last point came
    /// at most one STATUS interval before) to the complete plan.
    pub after_last: Duration,
    pub latency_p50: Option<f64>,
    pub latency_p99: Option<f64>,
    pub peak_rss_bytes: u64,
    /// Seconds per step of the fitting stage (`/metrics`).
    pub split: Vec<(String, f64)>,
}

/// Kills the child when dropped: a failed bench leaves nothing running.
struct Running(Child);

impl Drop for Running {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

pub fn run(building: &Path, sizes: &[usize], seed: u64) -> Result<(), Failure> {
    println!(
        "{:>10} {:>10} {:>11} {:>9} {:>10} {:>9} {:>9} {:>8}",
        "received",
        "stored",
        "end to end",
        "complete",
        "after last",
        "lat p50",
        "lat p99",
        "B/point"
    );
    for &size in sizes {
        let row = one(building, size, seed).map_err(Failure::runtime)?;
        let ms = |s: Option<f64>| s.map_or("-".into(), |s| format!("{:.0} ms", s * 1e3));
        println!(
            "{:>10} {:>10} {:>7.2} M/s {:>7.2} s {:>8.2} s {:>9} {:>9} {:>8.0}",
            row.received,
            row.stored,
            row.received as f64 / row.complete_at.as_secs_f64() / 1e6,
            row.complete_at.as_secs_f64(),
            row.after_last.as_secs_f64(),
            ms(row.latency_p50),
            ms(row.latency_p99),
            row.peak_rss_bytes as f64 / row.stored.max(1) as f64,
        );
        let split: Vec<String> = row
            .split
            .iter()
            .map(|(stage, s)| format!("{stage} {s:.2} s"))
            .collect();
        println!("  fitting stage: {}", split.join(", "));
    }
    Ok(())
}

fn one(building: &Path, size: usize, seed: u64) -> anyhow::Result<Row> {
    let exe = std::env::current_exe().context("this executable")?;
    let scan = simulated(&exe, building, size, seed)?;
    let work = std::env::temp_dir().join(format!("fenestra-bench-external-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&work);
    std::fs::create_dir_all(&work)?;
    let config = work.join("serve.toml");
    std::fs::write(&config, "[clients]\nstatus_interval_ms = 20\n")?;

    let mut fake = Command::new(&exe);
    fake.args([
        "fake-scanner",
        "--rate",
        "max",
        "--listen",
        "127.0.0.1:0",
        "--replay",
    ])
    .arg(&scan);
    let logs = [work.join("fake-scanner.log"), work.join("serve.log")];
    let (_fake, mut out) = spawn(fake, &logs[0])?;
    let scanner = announced(&mut out, "listening on ")?;

    let mut serve = Command::new(&exe);
    serve
        .args(["serve", "--listen", "127.0.0.1:0", "--http", "127.0.0.1:0"])
        .arg("--scanner")
        .arg(format!("tcp://{scanner}"))
        .arg("--state-dir")
        .arg(work.join("state"))
        .arg("--config")
        .arg(&config);
    let started = Instant::now();
    let (daemon, mut out) = spawn(serve, &logs[1])?;
    let client_at = announced(&mut out, "client protocol on ")?;
    let page = announced(&mut out, "page on http://")?;
    let page = page.trim_end_matches('/').to_string();
    // The daemon's further lines must not fill the pipe and stall it.
    std::thread::spawn(move || std::io::copy(&mut out, &mut std::io::sink()));

    let watched = watch(&client_at)?;
    let complete_at = watched.complete - started;
    let (received, stored) = final_counts(&page, watched.version)?;
    if stored == 0 {
        bail!(
            "the scan ended with {received} points received and none stored\n{}",
            logs.iter().map(|l| tail(l, 20)).collect::<String>()
        );
    }
    // The last point came after the last STATUS if none showed them all.
    let last_point_by = if watched.received == received {
        watched.last_point_by
    } else {
        watched.complete
    };
    let metrics = http_get(&page, "/metrics")?;
    let buckets = histogram(&metrics, "fenestra_plan_latency_seconds");
    let peak_rss_bytes = vm_hwm_bytes(daemon.0.id())?;
    let _ = nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(daemon.0.id() as i32),
        nix::sys::signal::Signal::SIGTERM,
    );
    drop(daemon);
    let _ = std::fs::remove_dir_all(&work);
    Ok(Row {
        received,
        stored,
        complete_at,
        after_last: watched.complete - last_point_by,
        latency_p50: quantile(&buckets, 0.5),
        latency_p99: quantile(&buckets, 0.99),
        peak_rss_bytes,
        split: stage_seconds(&metrics),
    })
}

/// `fenestra_stage_seconds_total` per stage, in the order `/metrics` has.
fn stage_seconds(metrics: &str) -> Vec<(String, f64)> {
    let prefix = "fenestra_stage_seconds_total{stage=\"";
    metrics
        .lines()
        .filter_map(|l| {
            let (stage, value) = l.strip_prefix(prefix)?.split_once("\"} ")?;
            Some((stage.to_string(), value.parse().ok()?))
        })
        .collect()
}

/// The scan of `building` at `size` points, simulated once and kept in
/// the temporary directory for later runs.
fn simulated(exe: &Path, building: &Path, size: usize, seed: u64) -> anyhow::Result<PathBuf> {
    let stem = building
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let scan = std::env::temp_dir().join(format!("fenestra-bench-{stem}-{size}-{seed}.ptx"));
    if !scan.exists() {
        let partial = scan.with_extension("partial.ptx");
        let status = Command::new(exe)
            .arg("simulate")
            .arg(building)
            .args([
                "--points",
                &size.to_string(),
                "--seed",
                &seed.to_string(),
                "-q",
                "--out",
            ])
            .arg(&partial)
            .status()?;
        if !status.success() {
            bail!("fenestra simulate {} failed: {status}", building.display());
        }
        std::fs::rename(&partial, &scan)?;
    }
    Ok(scan)
}

/// Starts `command` with its log (stderr) to the file `log`.
fn spawn(mut command: Command, log: &Path) -> anyhow::Result<(Running, BufReader<ChildStdout>)> {
    let log = std::fs::File::create(log).with_context(|| format!("creating {}", log.display()))?;
    let mut child = command
        .stdout(Stdio::piped())
        .stderr(log)
        .spawn()
        .context("starting fenestra")?;
    let out = child.stdout.take().ok_or_else(|| anyhow!("no stdout"))?;
    Ok((Running(child), BufReader::new(out)))
}

/// The last `lines` lines of the log at `path`, headed by its name.
fn tail(path: &Path, lines: usize) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let all: Vec<&str> = text.lines().collect();
    let from = all.len().saturating_sub(lines);
    format!("--- {}\n{}\n", path.display(), all[from..].join("\n"))
}

/// What follows `prefix` on the first stdout line that starts with it.
fn announced(out: &mut BufReader<ChildStdout>, prefix: &str) -> anyhow::Result<String> {
    let mut line = String::new();
    for _ in 0..32 {
        line.clear();
        if out.read_line(&mut line)? == 0 {
            break;
        }
        if let Some(rest) = line.trim().strip_prefix(prefix) {
            return Ok(rest.to_string());
        }
    }
    bail!("the process never said \"{prefix}...\"")
}

struct Watched {
    /// The count the last STATUS before the complete plan showed.
    received: u64,
    /// When a STATUS first showed that count: the last point came before.
    last_point_by: Instant,
    complete: Instant,
    /// The complete plan's version.
    version: u64,
}

/// Watches STATUS and PLAN (as deltas) until the complete plan.
fn watch(address: &str) -> anyhow::Result<Watched> {
    let stream = TcpStream::connect(address)?;
    stream.set_read_timeout(Some(LIMIT))?;
    let mut writer = stream.try_clone()?;
    writer.write_all(b"?WATCH={\"plan\":true,\"status\":true,\"delta\":true};\n")?;
    let mut lines = BufReader::new(stream).lines();
    let begun = Instant::now();
    let (mut received, mut since) = (0, Instant::now());
    while begun.elapsed() < LIMIT {
        let line = lines
            .next()
            .ok_or_else(|| anyhow!("the daemon closed the connection"))??;
        let now = Instant::now();
        let m: Value = serde_json::from_str(&line)?;
        match m["class"].as_str() {
            Some("STATUS") => {
                let r = m["points_received"].as_u64().unwrap_or(0);
                if r != received {
                    (received, since) = (r, now);
                }
            }
            Some("PLAN") if m["complete"] == true => {
                return Ok(Watched {
                    received,
                    last_point_by: since,
                    complete: now,
                    version: m["version"].as_u64().unwrap_or(0),
                });
            }
            _ => {}
        }
    }
    bail!("no complete plan within {} s", LIMIT.as_secs())
}

/// Points received and stored as of the complete plan `version`: STATUS
/// is rebuilt on a timer, and one from before that plan may still show
/// the scan's first frames.
fn final_counts(page: &str, version: u64) -> anyhow::Result<(u64, u64)> {
    let mut last = None;
    for _ in 0..200 {
        let status: Value = serde_json::from_str(&http_get(page, "/api/status")?)?;
        let count = |key: &str| status[key].as_u64().unwrap_or(0);
        let now = (count("points_received"), count("points_stored"));
        if count("plan_version") >= version {
            return Ok(now);
        }
        last = Some(now);
        std::thread::sleep(Duration::from_millis(50));
    }
    bail!("STATUS never reached plan {version}: {last:?}")
}

/// The body of `GET path` from the daemon's HTTP listener at `host`.
fn http_get(host: &str, path: &str) -> anyhow::Result<String> {
    let mut stream = TcpStream::connect(host)?;
    stream.set_read_timeout(Some(Duration::from_secs(10)))?;
    write!(
        stream,
        "GET {path} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n"
    )?;
    let mut reply = String::new();
    stream.read_to_string(&mut reply)?;
    let (head, body) = reply
        .split_once("\r\n\r\n")
        .ok_or_else(|| anyhow!("{path}: no HTTP reply"))?;
    if !head.starts_with("HTTP/1.1 200") {
        bail!("{path}: {}", head.lines().next().unwrap_or_default());
    }
    Ok(body.to_string())
}

/// A Prometheus histogram's cumulative buckets, `(le, count)`.
fn histogram(metrics: &str, name: &str) -> Vec<(f64, u64)> {
    let prefix = format!("{name}_bucket{{le=\"");
    metrics
        .lines()
        .filter_map(|l| {
            let (le, count) = l.strip_prefix(&prefix)?.split_once("\"} ")?;
            let le = if le == "+Inf" {
                f64::INFINITY
            } else {
                le.parse().ok()?
            };
            Some((le, count.parse().ok()?))
        })
        .collect()
}

fn vm_hwm_bytes(pid: u32) -> anyhow::Result<u64> {
    super::status_kb(&pid.to_string(), "VmHWM:")
        .map(|kb| kb * 1024)
        .ok_or_else(|| anyhow!("/proc/{pid}/status has no VmHWM"))
}
