//! The daemon's side of the scanner link: connect, identify the
//! instrument, read the setup's station, start the scan, and turn frames
//! into point batches in the project frame. Frames lost to CRC errors or
//! drops are asked for again (FEN_Resend); a dropped connection is
//! re-established with capped exponential backoff and the scan resumed
//! where it stood. Every frame is delivered exactly once.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use bytes::BytesMut;
use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt};
use tokio::net::TcpStream;
use tokio::sync::{mpsc, watch};

use super::codec::{Decoder, Message};
use super::frame::Frame;
use super::geocom::Line;
pub use super::grid::Grid;
use super::polar::Station;
use super::rpc;
use crate::cloud::{Batch, Point, Pose, Setup};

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

/// A TCP connection or a serial line.
trait Stream: AsyncRead + AsyncWrite + Unpin + Send {}
impl<T: AsyncRead + AsyncWrite + Unpin + Send> Stream for T {}

/// The device path and baud rate of a `serial://` address.
fn serial_address(address: &str) -> Option<(String, u32)> {
    let rest = address.strip_prefix("serial://")?;
    let (path, query) = rest.split_once('?').unwrap_or((rest, ""));
    let baud = query
        .split('&')
        .find_map(|kv| kv.strip_prefix("baud="))
        .and_then(|b| b.parse().ok())
        .unwrap_or(115_200);
    Some((path.to_string(), baud))
}

struct Conn {
    stream: Box<dyn Stream>,
    buf: BytesMut,
    decoder: Decoder,
    trid: u16,
    stats_seen: super::codec::DecoderStats,
}

/// Reply values, or the return code when it is not OK.
type Reply = Result<Vec<String>, u32>;

impl Session {
    async fn connect(&self) -> Result<Conn, Drop> {
        let stream: Box<dyn Stream> = match serial_address(&self.config.address) {
            Some((path, baud)) => {
                use tokio_serial::SerialPortBuilderExt;
                let port = tokio_serial::new(&path, baud)
                    .open_native_async()
                    .map_err(|e| Drop::Io(format!("{path}: {e}")))?;
                Box::new(port)
            }
            None => {
                let address = self
                    .config
                    .address
                    .strip_prefix("tcp://")
                    .unwrap_or(&self.config.address);
                let stream =
                    tokio::time::timeout(self.config.reply_timeout, TcpStream::connect(address))
                        .await
                        .map_err(|_| Drop::Io("connect timed out".into()))??;
                let _ = stream.set_nodelay(true);
                Box::new(stream)
            }
        };
        Ok(Conn {
            stream,
            buf: BytesMut::with_capacity(1 << 16),
            decoder: Decoder::new(),
            trid: 0,
            stats_seen: Default::default(),
        })
    }

    /// Delivers a frame unless it was delivered before.
    async fn frame(&mut self, f: Frame) -> Result<(), Drop> {
        self.counters.frames.fetch_add(1, Ordering::Relaxed);
        let Some(scan) = self.scan.as_mut() else {
            return Ok(());
        };
        let seq = f.seq as usize;
        if f.setup != scan.setup.id as u16 || seq >= scan.delivered.len() {
            return Ok(());
        }
        if scan.delivered[seq] {
            self.counters.duplicates.fetch_add(1, Ordering::Relaxed);
            return Ok(());
        }
        if seq > 0 && !scan.delivered[seq - 1] {
            self.counters.gaps.fetch_add(1, Ordering::Relaxed);
        }
        scan.delivered[seq] = true;
        scan.done += 1;
        self.counters
            .setup_frames_done
            .store(scan.done as u64, Ordering::Relaxed);
        let points: Vec<Point> = f
            .points
            .iter()
            .filter_map(|p| {
                let [x, y, z] = scan.station.point(p)?;
                Some(Point {
                    x,
                    y,
                    z,
                    intensity: Some(p.intensity),
                    rgb: None,
                })
            })
            .collect();
        self.counters
            .points
            .fetch_add(points.len() as u64, Ordering::Relaxed);
        let batch = Batch {
            setup: scan.setup.clone(),
            points,
        };
        self.tx
            .send(batch)
            .await
            .map_err(|_| Drop::Fatal(LinkError::Closed))
    }

    fn stop_wanted(&self) -> bool {
        *self.control.borrow() == Control::Stop
    }

    /// Reads what has arrived (waiting up to `wait`), handling frames;
    /// returns a reply line if one came, or `None` once the wait is over
    /// or what `until` names has happened.
    async fn pump(
        &mut self,
        conn: &mut Conn,
        wait: Duration,
        until: Until,
    ) -> Result<Option<Line>, Drop> {
        loop {
            while let Some(msg) = conn.decoder.next(&mut conn.buf) {
                match msg {
                    Message::Frame(f) => self.frame(f).await?,
                    Message::Line(line @ Line::Reply { .. }) => return Ok(Some(line)),
                    Message::Line(_) => {}
                }
            }
            if let Until::Frames { all_in } = until {
                // The last frame in: ask for the status now, not after `idle`.
                let complete = self
                    .scan
                    .as_ref()
                    .is_some_and(|s| s.done >= s.delivered.len());
                if (all_in && complete) || (self.stop_wanted() && !self.stop_sent) {
                    return Ok(None);
                }
            }
            let s = conn.decoder.stats();
            self.counters
                .crc_errors
                .fetch_add(s.crc_errors - conn.stats_seen.crc_errors, Ordering::Relaxed);
            self.counters
                .skipped_bytes
                .fetch_add(s.skipped - conn.stats_seen.skipped, Ordering::Relaxed);
            conn.stats_seen = s;
            match tokio::time::timeout(wait, conn.stream.read_buf(&mut conn.buf)).await {
                Err(_) => return Ok(None),
                Ok(Ok(0)) => return Err(Drop::Io("connection closed by the scanner".into())),
                Ok(Ok(n)) => {
                    self.counters.bytes.fetch_add(n as u64, Ordering::Relaxed);
                }
                Ok(Err(e)) => return Err(e.into()),
            }
        }
    }

    async fn request(
        &mut self,
        conn: &mut Conn,
        rpc_no: u32,
        params: Vec<String>,
    ) -> Result<Reply, Drop> {
        conn.trid = (conn.trid + 1) % 32768;
        let trid = conn.trid;
        let line = Line::Request {
            rpc: rpc_no,
            trid: Some(trid),
            crc: None,
            params,
        };
        conn.stream
            .write_all(format!("\n{}", line.encode(true)).as_bytes())
            .await?;
        let deadline = tokio::time::Instant::now() + self.config.reply_timeout;
        loop {
            let left = deadline.saturating_duration_since(tokio::time::Instant::now());
            if left.is_zero() {
                return Err(Drop::Io(format!("no reply to RPC {rpc_no}")));
            }
            if let Some(Line::Reply {
                rc_com,
                trid: t,
                rc,
                values,
                crc,
            }) = self.pump(conn, left, Until::Reply).await?
            {
                if t != trid || crc == Some(false) {
                    continue;
                }
                if rc_com != 0 {
                    return Ok(Err(rc_com));
                }
                return Ok(if rc == rpc::GRC_OK {
                    Ok(values)
                } else {
                    Err(rc)
                });
            }
        }
    }

    async fn status(&mut self, conn: &mut Conn) -> Result<Vec<f64>, Drop> {
        match self.request(conn, rpc::FEN_GET_SCAN_STATUS, vec![]).await? {
            Ok(v) => Ok(v.iter().map(|x| x.parse().unwrap_or(f64::NAN)).collect()),
            Err(rc) => Err(Drop::Io(format!("scan status refused ({rc})"))),
        }
    }

    /// A plain GeoCOM instrument: turn to each direction of the grid
    /// (AUT_MakePositioning), measure (BAP_MeasDistanceAngle), one column
    /// per batch. Slow, but how total stations are driven. Resumes at the
    /// next cell after a reconnect, and after a stop at the next direction.
    async fn point_by_point(&mut self, conn: &mut Conn, grid: Grid) -> Result<(), Drop> {
        let finite = [grid.hz[0], grid.hz[1], grid.v[0], grid.v[1]]
            .iter()
            .all(|v| v.is_finite());
        if !(finite
            && grid.hz_step > 0.0
            && grid.v_step > 0.0
            && grid.hz[1] >= grid.hz[0]
            && grid.v[1] >= grid.v[0])
        {
            return Err(Drop::Fatal(LinkError::InvalidGrid));
        }
        let f = |v: &[String], i: usize| v.get(i).and_then(|x| x.parse::<f64>().ok());
        let st = match self.request(conn, rpc::TMC_GET_STATION, vec![]).await? {
            Ok(v) => v,
            Err(rc) => return Err(Drop::Io(format!("station refused ({rc})"))),
        };
        let (Some(e0), Some(n0), Some(h0), Some(hi)) = (f(&st, 0), f(&st, 1), f(&st, 2), f(&st, 3))
        else {
            return Err(Drop::Io("malformed station".into()));
        };
        let station = Station {
            e0,
            n0,
            h0,
            hi,
            orientation: 0.0,
        };
        let setup = Arc::new(Setup::new(0, Pose::from_heading(0.0, [e0, n0, h0 + hi])));
        let cells = grid.cells();
        // Progress counts directions: a column of a slow instrument takes
        // long enough that the crew wants to see it move.
        self.counters
            .setup_frames
            .store(cells as u64, Ordering::Relaxed);
        let mut column = Vec::new();
        // `next_cell` moves only when a column is delivered, so a column
        // cut by a disconnect is measured again whole.
        let mut k = self.next_cell;
        while k < cells {
            // Held between two directions; going on where it stopped.
            self.hold(conn).await?;
            let (hz, v) = grid.cell(k);
            let turn = vec![
                super::geocom::double(hz, 9),
                super::geocom::double(v, 9),
                "0".into(),
                "0".into(),
                "0".into(),
            ];
            if let Err(rc) = self.request(conn, rpc::AUT_MAKE_POSITIONING, turn).await? {
                return Err(Drop::Io(format!("positioning refused ({rc})")));
            }
            // No target (TMC_DIST_ERROR) is a missing return, not a failure.
            if let Ok(m) = self
                .request(conn, rpc::BAP_MEAS_DISTANCE_ANGLE, vec!["1".into()])
                .await?
                && let (Some(mhz), Some(mv), Some(d)) = (f(&m, 0), f(&m, 1), f(&m, 2))
            {
                let [x, y, z] = station.project(mhz, mv, d);
                column.push(Point {
                    x,
                    y,
                    z,
                    intensity: None,
                    rgb: None,
                });
            }
            k += 1;
            self.counters
                .setup_frames_done
                .store(k as u64, Ordering::Relaxed);
            if k.is_multiple_of(grid.rows()) || k == cells {
                self.counters.frames.fetch_add(1, Ordering::Relaxed);
                self.counters
                    .points
                    .fetch_add(column.len() as u64, Ordering::Relaxed);
                let batch = Batch {
                    setup: setup.clone(),
                    points: std::mem::take(&mut column),
                };
                self.tx
                    .send(batch)
                    .await
                    .map_err(|_| Drop::Fatal(LinkError::Closed))?;
                self.next_cell = k;
            }
        }
        self.finished_setups = 1;
        self.counters.setups_done.store(1, Ordering::Relaxed);
        Ok(())
    }

    /// Waits while the crew wants the scanner stopped, asking it for a
    /// null reply now and then so a dead link is still noticed.
    async fn hold(&mut self, conn: &mut Conn) -> Result<(), Drop> {
        let mut control = self.control.clone();
        while self.stop_wanted() {
            self.counters.set_state(LinkState::Stopped);
            tokio::select! {
                changed = control.changed() => {
                    if changed.is_err() {
                        // Nobody can say `Start` any more: hold for good.
                        tokio::time::sleep(KEEPALIVE).await;
                    }
                }
                _ = tokio::time::sleep(KEEPALIVE) => {
                    if let Err(rc) = self.request(conn, rpc::COM_NULL_PROC, vec![]).await? {
                        return Err(Drop::Io(format!("NullProc refused ({rc})")));
                    }
                }
            }
        }
        self.counters.set_state(LinkState::Scanning);
        Ok(())
    }

    /// One connection's life: handshake, then scans until all are done.
    async fn connection(&mut self) -> Result<(), Drop> {
        let mut conn = self.connect().await?;
        let ok = |r: Reply, what: &str| r.map_err(|rc| Drop::Io(format!("{what} refused ({rc})")));
        ok(
            self.request(&mut conn, rpc::COM_NULL_PROC, vec![]).await?,
            "NullProc",
        )?;
        self.counters.set_state(LinkState::Scanning);
        // Identify the instrument: for the log and the crew.
        let name = self
            .request(&mut conn, rpc::CSV_GET_INSTRUMENT_NAME, vec![])
            .await?;
        let serial = self
            .request(&mut conn, rpc::CSV_GET_INSTRUMENT_NO, vec![])
            .await?;
        tracing::info!(
            "scanner at {}: {} serial {}",
            self.config.address,
            name.ok()
                .and_then(|v| v.first().cloned())
                .unwrap_or_else(|| "(unnamed)".into()),
            serial
                .ok()
                .and_then(|v| v.first().cloned())
                .unwrap_or_else(|| "?".into())
        );
        let extension = self
            .request(&mut conn, rpc::FEN_GET_EXTENSION, vec![])
            .await?;
        if extension == Err(rpc::COM_PROC_UNAVAIL) {
            return match self.config.grid {
                Some(grid) => self.point_by_point(&mut conn, grid).await,
                None => Err(Drop::Fatal(LinkError::NoExtension {
                    address: self.config.address.clone(),
                })),
            };
        }
        loop {
            if self.scan.is_none() {
                self.hold(&mut conn).await?;
                let v = ok(
                    self.request(&mut conn, rpc::FEN_GET_SCAN_SETUP, vec![])
                        .await?,
                    "scan setup",
                )?;
                let f: Vec<f64> = v.iter().map(|x| x.parse().unwrap_or(f64::NAN)).collect();
                let [id, e0, n0, h0, hi, orientation] = f[..] else {
                    return Err(Drop::Io("malformed scan setup".into()));
                };
                // Frames carry the setup id as 16 bits.
                let whole_id = id.fract() == 0.0 && (0.0..=f64::from(u16::MAX)).contains(&id);
                if !whole_id || !f.iter().all(|v| v.is_finite()) {
                    return Err(Drop::Io(format!("malformed scan setup {v:?}")));
                }
                let station = Station {
                    e0,
                    n0,
                    h0,
                    hi,
                    orientation,
                };
                let setup = Arc::new(Setup::new(
                    id as u32,
                    Pose::from_heading(0.0, [e0, n0, h0 + hi]),
                ));
                // The reply says how many frames the scan has. A scan
                // already running (started on a connection that died before
                // its reply) is adopted: its frames come again from 0.
                let total = match self.request(&mut conn, rpc::FEN_START_SCAN, vec![]).await? {
                    Ok(v) => {
                        let t = v.get(1).and_then(|t| t.parse::<f64>().ok());
                        let t =
                            t.ok_or_else(|| Drop::Io(format!("malformed start reply {v:?}")))?;
                        Some(frame_count(t, "start scan")?)
                    }
                    Err(rpc::GRC_SYSBUSY) => None,
                    Err(rc) => return Err(Drop::Io(format!("start scan refused ({rc})"))),
                };
                let total = match total {
                    Some(t) => t,
                    None => {
                        let st = self.status(&mut conn).await?;
                        ok(
                            self.request(
                                &mut conn,
                                rpc::FEN_RESEND,
                                vec!["0".into(), u32::MAX.to_string()],
                            )
                            .await?,
                            "resend",
                        )?;
                        frame_count(st.get(6).copied().unwrap_or(0.0), "scan status")?
                    }
                };
                self.counters.setup.store(id as u64, Ordering::Relaxed);
                self.counters
                    .setup_frames
                    .store(total as u64, Ordering::Relaxed);
                self.counters.setup_frames_done.store(0, Ordering::Relaxed);
                self.scan = Some(ScanProgress {
                    setup,
                    station,
                    delivered: vec![false; total],
                    done: 0,
                });
            } else {
                // Resuming after a reconnect: the live stream from the
                // frame after the last one in; holes below it are asked
                // for by the receive loop.
                let first = self
                    .scan
                    .as_ref()
                    .and_then(|s| s.delivered.iter().rposition(|d| *d))
                    .map_or(0, |last| last + 1);
                ok(
                    self.request(
                        &mut conn,
                        rpc::FEN_RESEND,
                        vec![first.to_string(), u32::MAX.to_string()],
                    )
                    .await?,
                    "resend",
                )?;
            }
            // Receive until every frame is in and the scan is over. The
            // first time all frames are in, the status is asked at once;
            // after that at the idle pace, so a slow scanner is not polled
            // in a tight loop.
            let mut early = true;
            self.stop_sent = false;
            let state = loop {
                if self
                    .pump(&mut conn, self.config.idle, Until::Frames { all_in: early })
                    .await?
                    .is_some()
                {
                    continue;
                }
                if self.stop_wanted() && !self.stop_sent {
                    // What was sent stays; the holes below it are asked
                    // for as usual, then the link holds.
                    ok(
                        self.request(&mut conn, rpc::FEN_STOP_SCAN, vec![]).await?,
                        "stop scan",
                    )?;
                    self.stop_sent = true;
                }
                early = self
                    .scan
                    .as_ref()
                    .is_none_or(|s| s.done < s.delivered.len());
                let st = self.status(&mut conn).await?;
                let state = st.first().copied().unwrap_or(f64::NAN) as u32;
                let live = st.get(3).copied().unwrap_or(0.0) as usize;
                let Some(scan) = self.scan.as_ref() else {
                    break state;
                };
                let missing: Vec<usize> = (0..live.min(scan.delivered.len()))
                    .filter(|&i| !scan.delivered[i])
                    .collect();
                let finished = state == SCAN_DONE || state == SCAN_STOPPED;
                if missing.is_empty() && finished && scan.done >= live {
                    break state;
                }
                // Ask again for the missing frames, as ranges.
                let mut ranges: Vec<(usize, usize)> = Vec::new();
                for m in missing {
                    match ranges.last_mut() {
                        Some((_, end)) if *end + 1 == m => *end = m,
                        _ => ranges.push((m, m)),
                    }
                }
                for (a, b) in ranges {
                    self.counters
                        .resent
                        .fetch_add((b - a + 1) as u64, Ordering::Relaxed);
                    ok(
                        self.request(
                            &mut conn,
                            rpc::FEN_RESEND,
                            vec![a.to_string(), b.to_string()],
                        )
                        .await?,
                        "resend",
                    )?;
                }
            };
            if self.stop_sent && state == SCAN_STOPPED {
                // We stopped it before its end: scanned again, whole, on
                // `Start`. (Stopped at the instrument, it counts as done.)
                self.scan = None;
                continue;
            }
            self.finished_setups += 1;
            self.counters
                .setups_done
                .store(self.finished_setups as u64, Ordering::Relaxed);
            let st = self.status(&mut conn).await?;
            let remaining = st.get(7).copied().unwrap_or(0.0) as usize;
            let id = self.scan.take().map_or(0, |s| s.setup.id);
            if remaining == 0 {
                return Ok(());
            }
            ok(
                self.request(
                    &mut conn,
                    rpc::FEN_SET_SCAN_SETUP,
                    vec![(id + 1).to_string()],
                )
                .await?,
                "next setup",
            )?;
        }
    }
}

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
