//! `fenestra watch ADDR`: the terminal client. Subscribes to plans and
//! status and keeps a summary a person can read over SSH: stories, walls
//! per story, coverage and rates. Redraws in place on a terminal, prints
//! a block per plan otherwise.

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

use clap::Args;
use serde_json::Value;
use tokio::io::{AsyncBufReadExt, AsyncRead, AsyncWrite, AsyncWriteExt, BufReader};

use super::{Failure, Global};

#[derive(Args)]
pub struct WatchArgs {
    /// `HOST:PORT`, or `unix:PATH` for the daemon's Unix socket.
    #[arg(default_value = "127.0.0.1:2948")]
    address: String,
    /// Print one summary once a plan and a status are in, and exit.
    #[arg(long)]
    once: bool,
    /// Exit after the plan of a finished scan.
    #[arg(long)]
    until_complete: bool,
    /// The watch or control token, for a daemon listening beyond loopback.
    #[arg(long, env = "FENESTRA_TOKEN", hide_env_values = true)]
    token: Option<String>,
}

pub fn run(_global: &Global, args: WatchArgs) -> Result<(), Failure> {
    let runtime = tokio::runtime::Runtime::new().map_err(Failure::runtime)?;
    runtime.block_on(async move {
        let fail = |e: std::io::Error| Failure::runtime(anyhow::anyhow!("{}: {e}", args.address));
        match args.address.strip_prefix("unix:") {
            Some(path) => {
                let s = tokio::net::UnixStream::connect(path).await.map_err(fail)?;
                watch(s, &args).await
            }
            None => {
                let s = tokio::net::TcpStream::connect(&args.address)
                    .await
                    .map_err(fail)?;
                watch(s, &args).await
            }
        }
    })
}

#[derive(Default)]
struct View {
    release: String,
    plan: Option<Value>,
    plan_at: Option<Instant>,
    status: Option<Value>,
}

async fn watch<S: AsyncRead + AsyncWrite + Unpin>(
    stream: S,
    args: &WatchArgs,
) -> Result<(), Failure> {
    let (r, mut w) = tokio::io::split(stream);
    let mut request = serde_json::json!({ "plan": true, "status": true });
    if let Some(t) = &args.token {
        request["token"] = t.as_str().into();
    }
    w.write_all(format!("?WATCH={request};\n").as_bytes())
        .await
        .map_err(Failure::runtime)?;
    let mut lines = BufReader::new(r).lines();
    let tty = std::io::stdout().is_terminal();
    let mut view = View::default();
    let mut drawn = Instant::now() - Duration::from_secs(10);
    while let Some(line) = lines.next_line().await.map_err(Failure::runtime)? {
        let Ok(msg) = serde_json::from_str::<Value>(&line) else {
            continue;
        };
        let mut new_plan = false;
        let mut new_status = false;
        match msg["class"].as_str() {
            Some("VERSION") => view.release = msg["release"].as_str().unwrap_or("?").into(),
            Some("PLAN") => {
                new_plan = true;
                view.plan_at = Some(Instant::now());
                view.plan = Some(msg);
            }
            Some("STATUS") => {
                new_status = true;
                view.status = Some(msg);
            }
            // Refused for want of a token: waiting would show nothing.
            Some("ERROR") if msg["code"].is_u64() => {
                return Err(Failure::runtime(anyhow::anyhow!(
                    "{}: {} (--token)",
                    args.address,
                    msg["message"].as_str().unwrap_or("refused")
                )));
            }
            Some("ERROR") => eprintln!("fenestra watch: {}", msg["message"]),
            _ => {}
        }
        let complete = view
            .plan
            .as_ref()
            .is_some_and(|p| p["complete"].as_bool() == Some(true));
        let ready = view.plan.is_some() && view.status.is_some();
        // A finished scan is summed up with a status that knows its last
        // plan, so the counters are final too.
        let caught_up = view
            .status
            .as_ref()
            .zip(view.plan.as_ref())
            .is_some_and(|(s, p)| s["plan_version"].as_u64() >= p["version"].as_u64());
        if args.once && ready || args.until_complete && complete && new_status && caught_up {
            return show(&summary(&view, &args.address));
        }
        // At most four redraws a second on a terminal; a block per plan
        // (at most one a second) in a log.
        let gap = if tty { 250 } else { 1000 };
        if ready && (tty || new_plan) && drawn.elapsed() >= Duration::from_millis(gap) {
            let clear = if tty { "\x1b[H\x1b[2J" } else { "" };
            show(&format!("{clear}{}\n", summary(&view, &args.address)))?;
            drawn = Instant::now();
        }
    }
    Err(Failure::runtime(anyhow::anyhow!(
        "{}: the daemon closed the connection",
        args.address
    )))
}

/// Writes to stdout; a closed stdout (`| head`) ends the watch quietly.
fn show(text: &str) -> Result<(), Failure> {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => std::process::exit(0),
        r => r.map_err(Failure::runtime),
    }
}

fn summary(v: &View, address: &str) -> String {
    let (Some(p), Some(s)) = (&v.plan, &v.status) else {
        return String::new();
    };
    let u = |x: &Value| x.as_u64().unwrap_or(0);
    let f = |x: &Value| x.as_f64().unwrap_or(0.0);
    let mut out = format!(
        "fenestra {} at {address}: scanner {} (setup {}, {:.0}% of its sweep, {} done)\n",
        v.release,
        s["scanner"].as_str().unwrap_or("?"),
        u(&s["setup"]),
        100.0 * f(&s["setup_progress"]),
        u(&s["setups_done"]),
    );
    if let Some(e) = s["error"].as_str() {
        out += &format!("  link error: {e}\n");
    }
    out += &format!(
        "points: {} received, {} stored, {:.2} M/s; frames resent {}, lost {}; reconnects {}\n",
        u(&s["points_received"]),
        u(&s["points_stored"]),
        f(&s["points_per_second"]) / 1e6,
        u(&s["frames_resent"]),
        u(&s["frames_lost"]),
        u(&s["reconnects"]),
    );
    let plan = &p["plan"];
    let walls = plan["walls"].as_array().cloned().unwrap_or_default();
    let stories = plan["stories"].as_array().cloned().unwrap_or_default();
    let total = u(&plan["points"]["total"]).max(1);
    out += &format!(
        "plan v{}{} ({:.1} s ago): {} stories, {} walls, {:.0}% of points explained; last refit {:.2} s\n",
        u(&p["version"]),
        if p["complete"].as_bool() == Some(true) {
            ", complete"
        } else {
            ""
        },
        v.plan_at.map_or(0.0, |t| t.elapsed().as_secs_f64()),
        stories.len(),
        walls.len(),
        100.0 * u(&plan["points"]["explained"]) as f64 / total as f64,
        f(&s["refit_seconds"]),
    );
    for st in &stories {
        let i = u(&st["index"]);
        let mine: Vec<&Value> = walls
            .iter()
            .filter(|w| {
                w["stories"]
                    .as_array()
                    .is_some_and(|a| a.iter().any(|x| x.as_u64() == Some(i)))
            })
            .collect();
        let length: f64 = mine
            .iter()
            .map(|w| {
                let (a, b) = (&w["start"], &w["end"]);
                (f(&b[0]) - f(&a[0])).hypot(f(&b[1]) - f(&a[1]))
            })
            .sum();
        let openings: usize = mine
            .iter()
            .map(|w| w["openings"].as_array().map_or(0, |o| o.len()))
            .sum();
        let floor = match (st["floor_source"].as_str(), st["floor_range"].as_array()) {
            (Some("inferred"), Some(r)) => {
                format!("{:.2} to {:.2} m (inferred)", f(&r[0]), f(&r[1]))
            }
            _ => format!("{:.2} m", f(&st["floor_z"])),
        };
        out += &format!(
            "  story {i}: ceiling {:.2} m, floor {floor}: {} walls, {length:.1} m of wall, {openings} openings\n",
            f(&st["ceiling_z"]),
            mine.len(),
        );
    }
    out
}
