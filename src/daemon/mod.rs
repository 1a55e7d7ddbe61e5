//! `fenestra serve`: the live daemon. The data path:
//!
//! scanner bytes → [`crate::scanner::link`] (tokio task: decode, resend,
//! reconnect) → point batches → bounded crossbeam channel → [`live`]
//! (its own thread: voxel store, journal, incremental and full fitting)
//! → versioned plan snapshots in a `watch` channel → [`clients`] (a task
//! per client: NDJSON over TCP and Unix sockets).
//!
//! The fitting thread never waits on a client, and the link never waits
//! on fitting for longer than the channel's capacity allows.

pub mod clients;
pub mod config;
pub mod http;
pub mod journal;
pub mod live;
pub mod notify;
pub mod protocol;
pub mod status;
pub mod store;
pub mod tracker;

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::atomic::AtomicU64;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use tokio::net::{TcpListener, UnixListener};
use tokio::sync::{mpsc, watch};

pub use config::Config;
use live::{FitCounters, LiveConfig, Snapshot, Stage};
use status::Status;

use crate::cloud::Batch;
use crate::scanner::link::{self, LinkCounters};

/// Batches in flight between the link and the fitting stage.
const BATCH_QUEUE: usize = 64;

#[derive(Debug, thiserror::Error)]
pub enum DaemonError {
    #[error(transparent)]
    Config(#[from] config::ConfigError),
    #[error(transparent)]
    Journal(#[from] journal::JournalError),
    #[error("listen on {address}: {source}")]
    Listen {
        address: String,
        source: std::io::Error,
    },
}

/// A running daemon: where it listens and what it publishes.
pub struct Daemon {
    pub tcp: Option<SocketAddr>,
    pub unix: Option<PathBuf>,
    pub http: Option<SocketAddr>,
    pub plans: watch::Receiver<Arc<Snapshot>>,
    pub status: watch::Receiver<Arc<Status>>,
    pub link: Arc<LinkCounters>,
    pub fit: Arc<FitCounters>,
    /// Points read back from the journal at start.
    pub resumed_points: u64,
    /// Keeps the plan channel open after the fitting thread is done.
    _plan_sender: watch::Sender<Arc<Snapshot>>,
}

/// Options for tests and benchmarks, not for the config file.
#[derive(Default)]
pub struct Hooks {
    pub latencies: Option<live::Latencies>,
}

impl Daemon {
    /// Binds the listeners, resumes from the journal and starts the link,
    /// the fitting thread and the client tasks on the current runtime.
    pub async fn start(config: Config, hooks: Hooks) -> Result<Daemon, DaemonError> {
        config.validate()?;
        let (journal, recovered) = match &config.state_dir {
            Some(dir) => {
                let (j, r) = journal::Journal::open(dir)?;
                (Some(j), r)
            }
            None => (None, journal::Recovered::default()),
        };
        let resumed_points = recovered.points;
        if resumed_points > 0 {
            tracing::info!("resumed {resumed_points} points from the journal");
        }
        let tcp = bind(&config.listen.tcp).await?;
        let http = bind(&config.listen.http).await?;
        let unix = match &config.listen.unix {
            Some(path) => {
                // A socket file left by a daemon that died.
                let _ = std::fs::remove_file(path);
                Some(
                    UnixListener::bind(path).map_err(|source| DaemonError::Listen {
                        address: path.display().to_string(),
                        source,
                    })?,
                )
            }
            None => None,
        };

        let (plan_tx, plans) = watch::channel(Arc::new(Snapshot::empty()));
        let fit = Arc::new(FitCounters::default());
        let plan_sender = plan_tx.clone();
        let stage = Stage::new(
            LiveConfig {
                voxel: config.store.voxel,
                publish_interval: Duration::from_millis(config.fit.publish_interval_ms),
                refit_growth: config.fit.refit_growth,
                refit_unexplained: config.fit.refit_unexplained,
            },
            journal,
            plan_tx,
            fit.clone(),
            hooks.latencies,
        );
        let (batch_tx, batch_rx) = crossbeam_channel::bounded::<Batch>(BATCH_QUEUE);
        std::thread::Builder::new()
            .name("fitting".into())
            .spawn(move || stage.run(recovered.batches, batch_rx))
            .map_err(|source| DaemonError::Listen {
                address: "fitting thread".into(),
                source,
            })?;

        let link_counters = Arc::new(LinkCounters::default());
        let error = Arc::new(Mutex::new(None));
        let (tx, rx) = mpsc::channel::<Batch>(BATCH_QUEUE);
        tokio::spawn(forward(rx, batch_tx));
        {
            let (config, counters, error) = (config.link(), link_counters.clone(), error.clone());
            tokio::spawn(async move {
                let address = config.address.clone();
                match link::run(config, tx, counters).await {
                    Ok(setups) => tracing::info!("scanner {address}: {setups} setups scanned"),
                    Err(e) => {
                        tracing::error!("scanner link: {e}");
                        if let Ok(mut slot) = error.lock() {
                            *slot = Some(e.to_string());
                        }
                    }
                }
            });
        }

        let clients = Arc::new(AtomicU64::new(0));
        let (status_tx, status) = watch::channel(Arc::new(Status::default()));
        tokio::spawn(status::run(
            status::Sources {
                address: config.scanner.address.clone(),
                link: link_counters.clone(),
                fit: fit.clone(),
                error,
                clients: clients.clone(),
            },
            status_tx,
            Duration::from_millis(250),
        ));
        let hub = Arc::new(clients::Hub {
            plans: plans.clone(),
            status: status.clone(),
            history: Mutex::new(Default::default()),
            clients,
            max_clients: config.clients.max_clients,
            max_command_bytes: config.clients.max_command_bytes,
            write_timeout: Duration::from_millis(config.clients.write_timeout_ms),
            status_interval: Duration::from_millis(config.clients.status_interval_ms),
        });
        tokio::spawn(hub.clone().record());

        let send_buffer = config.clients.send_buffer_bytes;
        let tcp_addr = tcp.as_ref().and_then(|l| l.local_addr().ok());
        if let Some(listener) = tcp {
            tokio::spawn(accept(Listener::Tcp(listener), hub.clone(), send_buffer));
        }
        if let Some(listener) = unix {
            tokio::spawn(accept(Listener::Unix(listener), hub.clone(), send_buffer));
        }
        let http_addr = http.as_ref().and_then(|l| l.local_addr().ok());
        if let Some(listener) = http {
            let app = http::router(Arc::new(http::HttpState {
                hub: hub.clone(),
                fit: fit.clone(),
            }));
            tokio::spawn(async move {
                if let Err(e) = axum::serve(listener, app).await {
                    tracing::error!("http: {e}");
                }
            });
        }
        Ok(Daemon {
            tcp: tcp_addr,
            http: http_addr,
            unix: config.listen.unix.clone(),
            plans,
            status,
            link: link_counters,
            fit,
            resumed_points,
            _plan_sender: plan_sender,
        })
    }
}

/// A TCP listener on `address`, or none for "".
async fn bind(address: &str) -> Result<Option<TcpListener>, DaemonError> {
    if address.is_empty() {
        return Ok(None);
    }
    let listener = TcpListener::bind(address)
        .await
        .map_err(|source| DaemonError::Listen {
            address: address.into(),
            source,
        })?;
    Ok(Some(listener))
}

enum Listener {
    Tcp(TcpListener),
    Unix(UnixListener),
}

/// Accepts clients for the daemon's life, a task each.
async fn accept(listener: Listener, hub: Arc<clients::Hub>, send_buffer: usize) {
    loop {
        let accepted = match &listener {
            Listener::Tcp(l) => l.accept().await.map(|(stream, peer)| {
                let _ = stream.set_nodelay(true);
                limit_send_buffer(&stream, send_buffer);
                tokio::spawn(clients::serve(stream, hub.clone(), peer.to_string()));
            }),
            Listener::Unix(l) => l.accept().await.map(|(stream, _)| {
                limit_send_buffer(&stream, send_buffer);
                tokio::spawn(clients::serve(stream, hub.clone(), "unix".into()));
            }),
        };
        if let Err(e) = accepted {
            // Out of descriptors, say: wait, do not spin.
            tracing::warn!("accept: {e}");
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    }
}

fn limit_send_buffer(socket: &impl std::os::fd::AsFd, bytes: usize) {
    use nix::sys::socket::{setsockopt, sockopt};
    if let Err(e) = setsockopt(socket, sockopt::SndBuf, &bytes) {
        tracing::debug!("SO_SNDBUF: {e}");
    }
}

/// From the link's tokio channel into the fitting stage's crossbeam one.
/// A full channel is waited out here, on the runtime, never by blocking a
/// worker thread; the link then slows, and the scanner's own buffer (or
/// a resend) covers the gap.
async fn forward(mut rx: mpsc::Receiver<Batch>, tx: crossbeam_channel::Sender<Batch>) {
    while let Some(mut batch) = rx.recv().await {
        loop {
            match tx.try_send(batch) {
                Ok(()) => break,
                Err(crossbeam_channel::TrySendError::Full(b)) => {
                    batch = b;
                    tokio::time::sleep(Duration::from_millis(1)).await;
                }
                Err(crossbeam_channel::TrySendError::Disconnected(_)) => return,
            }
        }
    }
}
