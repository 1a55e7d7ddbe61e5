//! The daemon's side of the scanner link: connect, identify the
//! instrument, read the setup's station, start the scan, and turn frames
//! into point batches in the project frame. Frames lost to CRC errors or
//! drops are asked for again (FEN_Resend); a dropped connection is
//! re-established with capped exponential backoff and the scan resumed
//! where it stood. Every frame is delivered exactly once.
//!
//! `conn` is one connection's transport, `streaming` the scans of an
//! instrument with the streaming extension, `point_by_point` a plain
//! GeoCOM instrument driven direction by direction.

mod conn;
mod point_by_point;
mod streaming;

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use tokio::sync::{mpsc, watch};

pub use super::grid::Grid;
use super::polar::Station;
use crate::cloud::{Batch, Setup};

/// What the link has seen, for the daemon's status.
#[derive(Debug, Default)]
pub struct LinkCounters {
    pub frames: AtomicU64,
    pub points: AtomicU64,
    pub bytes: AtomicU64,
    pub crc_errors: AtomicU64,
    pub skipped_bytes: AtomicU64,
    /// Frames asked for again.
    pub resent: AtomicU64,
    /// Sequence gaps noticed.
    pub gaps: AtomicU64,
    /// Frames received twice (dropped, not delivered).
    pub duplicates: AtomicU64,
    pub reconnects: AtomicU64,
    /// A [`LinkState`] as its number.
    pub state: AtomicU64,
    /// The setup being scanned, its frame count and the frames in.
    pub setup: AtomicU64,
    pub setup_frames: AtomicU64,
    pub setup_frames_done: AtomicU64,
    pub setups_done: AtomicU64,
}

/// Where the link stands, for status messages.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LinkState {
    #[default]
    Connecting = 0,
    Scanning = 1,
    Reconnecting = 2,
    Finished = 3,
    Failed = 4,
    /// Held by a stop command until told to scan again.
    Stopped = 5,
    /// A watched folder (`dir://`) with no file to read just now.
    Watching = 6,
}

/// What the crew wants of the scanner.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Control {
    /// Scan every setup (the default).
    #[default]
    Start,
    /// Stop the running sweep now and start none until `Start`: the frames
    /// already sent are kept, and on `Start` a streaming setup is scanned
    /// again from its start (a point-by-point grid goes on from the next
    /// direction).
    Stop,
}

/// FEN_GetScanStatus states (protocol/scanner.md).
const SCAN_DONE: u32 = 2;
const SCAN_STOPPED: u32 = 3;

/// How often a held link proves the scanner is still there.
const KEEPALIVE: Duration = Duration::from_secs(1);

impl LinkCounters {
    pub fn set_state(&self, state: LinkState) {
        self.state.store(state as u64, Ordering::Relaxed);
    }

    pub fn state(&self) -> LinkState {
        match self.state.load(Ordering::Relaxed) {
            1 => LinkState::Scanning,
            2 => LinkState::Reconnecting,
            3 => LinkState::Finished,
            4 => LinkState::Failed,
            5 => LinkState::Stopped,
            6 => LinkState::Watching,
            _ => LinkState::Connecting,
        }
    }

    /// Fraction of the current setup's sweep received, 0..=1.
    pub fn setup_progress(&self) -> f64 {
        let total = self.setup_frames.load(Ordering::Relaxed);
        if total == 0 {
            return 0.0;
        }
        self.setup_frames_done.load(Ordering::Relaxed) as f64 / total as f64
    }
}

#[derive(Debug, Clone)]
pub struct LinkConfig {
    /// `tcp://host:port` (or just `host:port`), or
    /// `serial:///dev/ttyUSB0?baud=115200`.
    pub address: String,
    /// A request unanswered this long ends the connection.
    pub reply_timeout: Duration,
    /// No frame for this long: ask for the status (and for what is missing).
    pub idle: Duration,
    pub max_backoff: Duration,
    /// Consecutive failed connections before giving up.
    pub max_attempts: u32,
    /// For a plain GeoCOM instrument (no streaming extension): the grid to
    /// measure point by point. Without it such an instrument is an error.
    pub grid: Option<Grid>,
}

impl LinkConfig {
    pub fn new(address: impl Into<String>) -> LinkConfig {
        LinkConfig {
            address: address.into(),
            reply_timeout: Duration::from_secs(3),
            idle: Duration::from_millis(200),
            max_backoff: Duration::from_secs(2),
            max_attempts: 20,
            grid: None,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    #[error("scanner at {address} unreachable after {attempts} attempts: {last}")]
    Unreachable {
        address: String,
        attempts: u32,
        last: String,
    },
    #[error("scanner at {address} has no streaming extension (a plain GeoCOM instrument)")]
    NoExtension { address: String },
    #[error("the receiver of point batches has gone")]
    Closed,
    #[error("point-by-point grid needs positive, finite steps and ranges")]
    InvalidGrid,
}

/// No setup has more frames than this (of up to 4096 points each: 68 G
/// points); a larger count from the scanner is a fault, not an allocation.
pub const MAX_SETUP_FRAMES: usize = 1 << 24;

/// A frame count the scanner sent, within [`MAX_SETUP_FRAMES`].
fn frame_count(n: f64, what: &str) -> Result<usize, Drop> {
    if n.is_finite() && n >= 0.0 && n <= MAX_SETUP_FRAMES as f64 {
        Ok(n as usize)
    } else {
        Err(Drop::Io(format!(
            "{what}: {n} frames (at most {MAX_SETUP_FRAMES})"
        )))
    }
}

/// Why a connection ended.
#[derive(Debug)]
enum Drop {
    Io(String),
    Fatal(LinkError),
}

impl From<std::io::Error> for Drop {
    fn from(e: std::io::Error) -> Self {
        Drop::Io(e.to_string())
    }
}

/// Progress of one setup's scan, kept across reconnections.
struct ScanProgress {
    setup: Arc<Setup>,
    station: Station,
    /// Frames delivered, by sequence number.
    delivered: Vec<bool>,
    done: usize,
}

struct Session {
    config: LinkConfig,
    counters: Arc<LinkCounters>,
    tx: mpsc::Sender<Batch>,
    scan: Option<ScanProgress>,
    finished_setups: usize,
    /// Point-by-point scans: the next grid cell to measure.
    next_cell: usize,
    control: watch::Receiver<Control>,
    /// FEN_StopScan went out for the running sweep.
    stop_sent: bool,
}

/// What a [`Session::pump`] waits for besides a reply.
#[derive(Clone, Copy)]
enum Until {
    /// A reply, or the wait is over.
    Reply,
    /// Also: a stop command, and (with `all_in`) the setup's last frame.
    Frames { all_in: bool },
}

/// Reply values, or the return code when it is not OK.
type Reply = Result<Vec<String>, u32>;

/// Runs the link until every setup's scan is in. Batches go to `tx`.
pub async fn run(
    config: LinkConfig,
    tx: mpsc::Sender<Batch>,
    counters: Arc<LinkCounters>,
) -> Result<usize, LinkError> {
    run_controlled(config, tx, counters, watch::channel(Control::Start).1).await
}

/// [`run`], stopped and started again by `control`.
pub async fn run_controlled(
    config: LinkConfig,
    tx: mpsc::Sender<Batch>,
    counters: Arc<LinkCounters>,
    control: watch::Receiver<Control>,
) -> Result<usize, LinkError> {
    let mut session = Session {
        config,
        counters,
        tx,
        scan: None,
        finished_setups: 0,
        next_cell: 0,
        control,
        stop_sent: false,
    };
    let mut failures = 0u32;
    let mut backoff = Duration::from_millis(50);
    loop {
        let progress_before = session.counters.frames.load(Ordering::Relaxed);
        match session.connection().await {
            Ok(()) => {
                session.counters.set_state(LinkState::Finished);
                return Ok(session.finished_setups);
            }
            Err(Drop::Fatal(e)) => {
                session.counters.set_state(LinkState::Failed);
                return Err(e);
            }
            Err(Drop::Io(why)) => {
                session.counters.set_state(LinkState::Reconnecting);
                tracing::info!(
                    "scanner link to {}: {why}; reconnecting",
                    session.config.address
                );
                // A connection that brought frames resets the backoff.
                if session.counters.frames.load(Ordering::Relaxed) > progress_before {
                    failures = 0;
                    backoff = Duration::from_millis(50);
                } else {
                    failures += 1;
                }
                if failures >= session.config.max_attempts {
                    session.counters.set_state(LinkState::Failed);
                    return Err(LinkError::Unreachable {
                        address: session.config.address.clone(),
                        attempts: failures,
                        last: why,
                    });
                }
                session.counters.reconnects.fetch_add(1, Ordering::Relaxed);
                tokio::time::sleep(backoff).await;
                backoff = (backoff * 2).min(session.config.max_backoff);
            }
        }
    }
}
