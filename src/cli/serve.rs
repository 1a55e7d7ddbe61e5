//! `fenestra serve --scanner URL`: the live daemon (src/daemon). Prints
//! where it listens, one line per listener, then runs until SIGINT or
//! SIGTERM, and then stops gracefully (`Daemon::shutdown`).

use std::io::{IsTerminal, Write};
use std::path::PathBuf;

use clap::Args;
use fenestra::daemon::config::{ConfigError, LogFormat, line_of};
use fenestra::daemon::{Config, Daemon, DaemonError, Hooks};
use fenestra::scanner::grid::GridWindow;
use tokio::signal::unix::{SignalKind, signal};

use super::{Failure, Global};

#[derive(Args)]
pub struct ServeArgs {
    /// `tcp://HOST:PORT` or `serial:///dev/ttyUSB0?baud=115200`.
    #[arg(long)]
    scanner: Option<String>,
    /// A plain GeoCOM instrument (a total station): measure this window
    /// point by point, `AZ0:AZ1:EL0:EL1:STEP` in degrees (azimuth is the
    /// horizontal angle, elevation above the horizon).
    #[arg(long, value_parser = parse_grid, value_name = "AZ0:AZ1:EL0:EL1:STEP")]
    grid: Option<GridWindow>,
    /// The client protocol on TCP (default 127.0.0.1:2948; "" for none).
    #[arg(long)]
    listen: Option<String>,
    /// The field page and HTTP API (default 127.0.0.1:2949; "" for none).
    #[arg(long)]
    http: Option<String>,
    /// The client protocol on a Unix socket too.
    #[arg(long)]
    unix: Option<PathBuf>,
    /// Keep the scan journal here, and resume from it.
    #[arg(long)]
    state_dir: Option<PathBuf>,
    /// A TOML file of options (protocol/config.md); flags override it.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Print the effective configuration and exit.
    #[arg(long)]
    print_config: bool,
    #[arg(long, value_enum)]
    log_format: Option<LogFormat>,
}

impl ServeArgs {
    /// A config error with the file and line that set the key, when the
    /// config file did (a flag may have).
    fn located(&self, e: ConfigError) -> anyhow::Error {
        let ConfigError::Invalid { field, .. } = &e else {
            return e.into();
        };
        let at = self.config.as_ref().and_then(|path| {
            let text = std::fs::read_to_string(path).ok()?;
            Some((path, line_of(&text, field)?))
        });
        match at {
            Some((path, line)) => anyhow::anyhow!("{}: line {line}: {e}", path.display()),
            None => e.into(),
        }
    }

    /// The config file with the flags laid over it.
    pub fn config(&self) -> Result<Config, Failure> {
        let bad = |e: anyhow::Error| Failure { error: e, code: 2 };
        let mut c = match &self.config {
            Some(path) => Config::load(path).map_err(|e| bad(e.into()))?,
            None => Config::default(),
        };
        if let Some(s) = &self.scanner {
            c.scanner.address = s.clone();
        }
        if let Some(g) = self.grid {
            c.scanner.grid = Some(g);
        }
        if let Some(l) = &self.listen {
            c.listen.tcp = l.clone();
        }
        if let Some(h) = &self.http {
            c.listen.http = h.clone();
        }
        if let Some(u) = &self.unix {
            c.listen.unix = Some(u.clone());
        }
        if let Some(d) = &self.state_dir {
            c.state_dir = Some(d.clone());
        }
        if let Some(f) = self.log_format {
            c.log.format = f;
        }
        Ok(c)
    }
}

fn parse_grid(text: &str) -> Result<GridWindow, String> {
    GridWindow::parse(text).map_err(|e| e.0)
}

pub fn run(global: &Global, args: ServeArgs) -> Result<(), Failure> {
    let config = args.config()?;
    if args.print_config {
        print!("{}", config.to_toml());
        return Ok(());
    }
    super::init_logging(global, config.log.format, "info");
    config.validate().map_err(|e| Failure {
        error: args.located(e),
        code: 2,
    })?;
    give_back_large_allocations();
    let runtime = tokio::runtime::Runtime::new().map_err(Failure::runtime)?;
    runtime.block_on(async move {
        // A file-size limit (ulimit -f) makes a journal write fail, which
        // the journal survives; SIGXFSZ's default would kill the daemon.
        let _file_size_limit = signal(SignalKind::from_raw(libc::SIGXFSZ));
        let daemon = Daemon::start(config, Hooks::default())
            .await
            .map_err(|e| match e {
                // Another daemon's directory: a usage error, not a fault.
                DaemonError::Locked(_) => Failure {
                    error: e.into(),
                    code: 2,
                },
                e => Failure::runtime(e),
            })?;
        announce(&daemon);
        fenestra::daemon::notify::notify("READY=1");
        shutdown_signal().await;
        fenestra::daemon::notify::notify("STOPPING=1");
        let limit = fenestra::daemon::SHUTDOWN;
        if tokio::time::timeout(limit, daemon.shutdown())
            .await
            .is_err()
        {
            tracing::error!("not stopped within {limit:?}: exiting anyway");
        }
        Ok(())
    })
}

/// The lines tests and scripts wait for.
pub fn announce(daemon: &Daemon) {
    if daemon.resumed_points > 0 {
        println!("resumed {} points from the journal", daemon.resumed_points);
    }
    if let Some(a) = daemon.tcp {
        println!("client protocol on {a}");
    }
    if let Some(p) = &daemon.unix {
        println!("client protocol on unix:{}", p.display());
    }
    if let Some(a) = daemon.http {
        println!("page on http://{a}/");
    }
    match (&daemon.tokens, &daemon.state_dir) {
        // Generated: shown this once on a terminal. Anywhere else (the
        // system log under systemd) only where they are: the files are
        // 0600, the log is read more widely.
        (Some((_, true)), Some(dir)) if !std::io::stdout().is_terminal() => {
            use fenestra::daemon::auth::{CONTROL_FILE, WATCH_FILE};
            println!("watch token in {}", dir.join(WATCH_FILE).display());
            println!("control token in {}", dir.join(CONTROL_FILE).display());
        }
        (Some((t, true)), _) => {
            println!("watch token: {}", t.watch);
            println!("control token: {}", t.control);
        }
        (Some((_, false)), _) => {
            println!("beyond loopback a token is needed (config [auth] or the state directory)")
        }
        (None, _) => {}
    }
    let _ = std::io::stdout().flush();
}

pub async fn shutdown_signal() {
    match signal(SignalKind::terminate()) {
        Ok(mut term) => {
            tokio::select! {
                _ = tokio::signal::ctrl_c() => {}
                _ = term.recv() => {}
            }
        }
        Err(_) => {
            let _ = tokio::signal::ctrl_c().await;
        }
    }
    tracing::info!("shutting down");
}

/// Allocations of this size or more are mapped on their own, and handed
/// back to the system when freed.
const OWN_MAPPING: libc::c_int = 4 << 20;
/// Free memory an arena keeps before handing it back. A fixed mapping
/// threshold leaves glibc's at 128 kB, and a refit's buffers of a few
/// megabytes were then handed back and faulted in again at every step
/// (a batch fit under that setting takes a fifth longer). A refit hands
/// its arenas' memory back once its plan is out.
const KEPT_FREE: libc::c_int = 64 << 20;

/// A refit's copies are freed by the thread that made them; glibc would
/// keep that memory in the thread's arena, and raise its mapping
/// threshold after each large free until nothing is given back. A fixed
/// threshold keeps the daemon's peak at what it holds at once (issue 14:
/// 81 to 65 bytes per stored point at 5 million points).
fn give_back_large_allocations() {
    #[cfg(target_env = "gnu")]
    // SAFETY: sets a malloc parameter before any thread is started.
    unsafe {
        if libc::mallopt(libc::M_MMAP_THRESHOLD, OWN_MAPPING) == 0 {
            tracing::debug!("mallopt(M_MMAP_THRESHOLD) refused");
        }
        if libc::mallopt(libc::M_TRIM_THRESHOLD, KEPT_FREE) == 0 {
            tracing::debug!("mallopt(M_TRIM_THRESHOLD) refused");
        }
    }
}
