//! Clients of the daemon over TCP and Unix sockets: one task each, so a
//! client's errors and slowness stay in its task. A client that stops
//! reading skips to the latest plan (the watch channel holds only that)
//! and is dropped once a write has waited `write_timeout`.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use bytes::BytesMut;
use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt};
use tokio::sync::{broadcast, mpsc, watch};
use tokio_util::codec::{Decoder, LinesCodec, LinesCodecError};

use super::admission::{Slot, Slots};
use super::auth::{Access, Tokens, WATCH_ONLY};
use super::live::Snapshot;
use super::protocol::{self, Command, Watch};
use super::status::Status;
use crate::scanner::link::{Control, LinkState};

/// Plans kept for deltas against a version a client names.
const HISTORY: usize = 32;

/// What every client task shares.
pub struct Hub {
    pub plans: watch::Receiver<Arc<Snapshot>>,
    pub status: watch::Receiver<Arc<Status>>,
    pub history: Mutex<VecDeque<Arc<Snapshot>>>,
    pub slots: Slots,
    pub max_command_bytes: usize,
    pub write_timeout: Duration,
    pub status_interval: Duration,
    /// What the crew wants of the scanner; the link follows it.
    pub control: watch::Sender<Control>,
    /// Set when some listener is beyond loopback.
    pub tokens: Option<Tokens>,
    /// Random per start (VERSION, PLAN): a `since` is honoured only with it.
    pub session: String,
    /// True once the daemon stops: each client gets a last STATUS and is
    /// closed.
    pub stopping: watch::Receiver<bool>,
    /// The source's own errors (a file of a watched folder that could not
    /// be read), to every client as ERROR.
    pub source_errors: Option<broadcast::Sender<String>>,
    /// The latest suggested setups, and where to ask for new ones.
    pub suggestions: watch::Receiver<Arc<super::live::Suggested>>,
    pub suggest_asked: Arc<std::sync::atomic::AtomicBool>,
}

impl Hub {
    /// The latest suggestions, asking the fitting stage for new ones
    /// (made with its next refit).
    pub fn ask_suggestions(&self) -> Arc<super::live::Suggested> {
        self.suggest_asked
            .store(true, std::sync::atomic::Ordering::Relaxed);
        self.suggestions.borrow().clone()
    }

    /// Keeps the last plans for deltas. Runs for the daemon's life.
    pub async fn record(self: Arc<Hub>) {
        let mut rx = self.plans.clone();
        loop {
            let s = rx.borrow_and_update().clone();
            if let Ok(mut h) = self.history.lock() {
                if h.back().is_none_or(|b| b.version != s.version) {
                    h.push_back(s);
                }
                while h.len() > HISTORY {
                    h.pop_front();
                }
            }
            if rx.changed().await.is_err() {
                return;
            }
        }
    }

    fn version(&self, v: u64) -> Option<Arc<Snapshot>> {
        // The latest first: `record` may not have kept it yet.
        let latest = self.plans.borrow().clone();
        if latest.version == v {
            return Some(latest);
        }
        let h = self.history.lock().ok()?;
        h.iter().find(|s| s.version == v).cloned()
    }

    /// What a presented token allows.
    pub fn access(&self, token: &str) -> Access {
        self.tokens
            .as_ref()
            .map_or(Access::None, |t| t.access(token))
    }

    /// Whether one more admitted client fits.
    pub fn full(&self) -> bool {
        self.slots.full()
    }

    /// Carries out a control command, or says why not.
    pub fn command(&self, control: Control) -> Result<LinkState, String> {
        let state = self.status.borrow().scanner;
        let ended = match state {
            LinkState::Finished => "finished: every setup is scanned",
            LinkState::Failed => "failed (see STATUS error)",
            _ => {
                self.control.send_replace(control);
                return Ok(state);
            }
        };
        Err(format!("the scanner link has {ended}"))
    }
}

/// Serves one client until it leaves, misbehaves past its limits, or
/// stops reading for too long. `access` is what it may do before it
/// shows a token.
pub async fn serve<S>(stream: S, hub: Arc<Hub>, peer: String, access: Access)
where
    S: AsyncRead + AsyncWrite + Send + 'static,
{
    let (reader, mut writer) = tokio::io::split(stream);
    let mut slot = match Slot::take(&hub.slots, access != Access::None) {
        Ok(slot) => slot,
        Err(why) => {
            let msg = protocol::error(&why);
            let _ = tokio::time::timeout(hub.write_timeout, writer.write_all(msg.as_bytes())).await;
            tracing::warn!("client {peer}: refused, {why}");
            return;
        }
    };
    tracing::info!("client {peer}: connected");
    let (cmd_tx, cmd_rx) = mpsc::channel(16);
    let reading = tokio::spawn(read_commands(reader, cmd_tx, hub.max_command_bytes));
    let why = match write_loop(&mut writer, cmd_rx, &hub, access, &mut slot).await {
        Ok(()) => "left".to_string(),
        Err(e) => e,
    };
    reading.abort();
    tracing::info!("client {peer}: {why}");
}

/// A command line, or a complaint about one.
type Incoming = Result<String, String>;

async fn read_commands<R: AsyncRead + Unpin>(
    mut reader: R,
    tx: mpsc::Sender<Incoming>,
    max: usize,
) {
    let mut codec = LinesCodec::new_with_max_length(max);
    let mut buf = BytesMut::with_capacity(1024);
    loop {
        loop {
            let item = match codec.decode(&mut buf) {
                Ok(Some(line)) => Ok(line),
                Ok(None) => break,
                Err(LinesCodecError::MaxLineLengthExceeded) => {
                    Err(format!("command longer than {max} bytes, discarded"))
                }
                Err(LinesCodecError::Io(_)) => return,
            };
            if tx.send(item).await.is_err() {
                return;
            }
        }
        match reader.read_buf(&mut buf).await {
            Ok(0) | Err(_) => {
                // A last command without its newline still counts.
                if let Ok(Some(line)) = codec.decode_eof(&mut buf) {
                    let _ = tx.send(Ok(line)).await;
                }
                return;
            }
            Ok(_) => {}
        }
    }
}

/// What one client has been sent.
struct Sent {
    watch: Watch,
    plan: Option<Arc<Snapshot>>,
    skipped: u64,
    access: Access,
    /// The coverage version last sent.
    coverage: u64,
}

/// What a client is fed besides its commands: the daemon's channels, and
/// the clocks of its STATUS and of its token.
struct Feeds {
    stopping: watch::Receiver<bool>,
    source_errors: Option<broadcast::Receiver<String>>,
    suggestions: watch::Receiver<Arc<super::live::Suggested>>,
    plans: watch::Receiver<Arc<Snapshot>>,
    ticker: tokio::time::Interval,
    token_deadline: tokio::time::Instant,
}

impl Feeds {
    fn of(hub: &Hub) -> Feeds {
        let now = tokio::time::Instant::now();
        // The first STATUS goes with the WATCH reply, not at once again.
        let mut ticker = tokio::time::interval_at(now + hub.status_interval, hub.status_interval);
        ticker.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        Feeds {
            stopping: hub.stopping.clone(),
            source_errors: hub.source_errors.as_ref().map(|e| e.subscribe()),
            suggestions: hub.suggestions.clone(),
            plans: hub.plans.clone(),
            ticker,
            token_deadline: now + hub.slots.token_timeout,
        }
    }
}

/// The client's side of the socket, each write bounded by the hub's
/// write timeout.
struct Out<'w, W> {
    writer: &'w mut W,
    timeout: Duration,
}

impl<W: AsyncWrite + Unpin> Out<'_, W> {
    /// Writes one message, giving up after the timeout: the client is
    /// dropped.
    async fn send(&mut self, msg: String) -> Result<(), String> {
        match tokio::time::timeout(self.timeout, self.writer.write_all(msg.as_bytes())).await {
            Ok(Ok(())) => Ok(()),
            Ok(Err(e)) => Err(format!("write failed: {e}")),
            Err(_) => Err(format!(
                "dropped: took no data for {:.1} s",
                self.timeout.as_secs_f64()
            )),
        }
    }

    /// REFUSED 401 with `why`, and the connection ends for it.
    async fn refuse(&mut self, why: String) -> Result<(), String> {
        self.send(protocol::refused(401, &why)).await?;
        Err(why)
    }
}

async fn write_loop<'a, W: AsyncWrite + Unpin>(
    writer: &mut W,
    mut commands: mpsc::Receiver<Incoming>,
    hub: &'a Hub,
    access: Access,
    slot: &mut Slot<'a>,
) -> Result<(), String> {
    let mut out = Out {
        writer,
        timeout: hub.write_timeout,
    };
    let mut feeds = Feeds::of(hub);
    out.send(protocol::version(&hub.session)).await?;
    let mut sent = Sent {
        watch: Watch::default(),
        plan: None,
        skipped: 0,
        access,
        coverage: 0,
    };
    let mut ended = false;
    loop {
        let watching = sent.watch.enable;
        let entitled = sent.access != Access::None;
        tokio::select! {
            cmd = commands.recv() => {
                let Some(cmd) = cmd else { return Ok(()) };
                command(&mut out, cmd, &mut sent, hub, &mut feeds.plans, slot).await?;
            }
            _ = stopped(&mut feeds.stopping) => {
                if entitled {
                    let status = hub.status.borrow().clone();
                    out.send(protocol::status(&status)).await?;
                }
                return Err("the daemon is stopping".into());
            }
            changed = feeds.suggestions.changed(), if watching && sent.watch.suggest => {
                if changed.is_ok() {
                    let latest = feeds.suggestions.borrow_and_update().clone();
                    out.send(protocol::suggest(&latest)).await?;
                } else {
                    sent.watch.suggest = false;
                }
            }
            message = next_error(&mut feeds.source_errors), if entitled => {
                out.send(protocol::error(&message)).await?;
            }
            _ = slot.evicted() => {
                return out.refuse("closed without a token, to make room for a newer connection".into()).await;
            }
            _ = tokio::time::sleep_until(feeds.token_deadline), if slot.is_pending() => {
                let secs = hub.slots.token_timeout.as_secs_f64();
                return out.refuse(format!("no token within {secs:.0} s: closed")).await;
            }
            changed = feeds.plans.changed(), if watching && sent.watch.plan && !ended => {
                if changed.is_err() {
                    // No plan will come again; status and commands go on.
                    ended = true;
                    continue;
                }
                let latest = feeds.plans.borrow_and_update().clone();
                out.send(plan_message(&latest, &mut sent, &hub.session)).await?;
            }
            _ = feeds.ticker.tick(), if watching && (sent.watch.status || sent.watch.coverage) => {
                tick(&mut out, &mut sent, hub, &feeds.plans).await?;
            }
        }
    }
}

/// A command's answers, then the slot it may now hold: a client refused
/// one is told why and closed.
async fn command<'a, W: AsyncWrite + Unpin>(
    out: &mut Out<'_, W>,
    cmd: Incoming,
    sent: &mut Sent,
    hub: &'a Hub,
    plans: &mut watch::Receiver<Arc<Snapshot>>,
    slot: &mut Slot<'a>,
) -> Result<(), String> {
    for msg in answer(cmd, sent, hub, plans) {
        out.send(msg).await?;
    }
    if sent.access != Access::None
        && let Err(why) = slot.admit(&hub.slots)
    {
        out.send(protocol::error(&why)).await?;
        return Err(format!("refused, {why}"));
    }
    Ok(())
}

/// The periodic STATUS and COVERAGE, as the client watches them.
async fn tick<W: AsyncWrite + Unpin>(
    out: &mut Out<'_, W>,
    sent: &mut Sent,
    hub: &Hub,
    plans: &watch::Receiver<Arc<Snapshot>>,
) -> Result<(), String> {
    if sent.watch.status {
        let status = hub.status.borrow().clone();
        out.send(protocol::status(&status)).await?;
    }
    let latest = plans.borrow().clone();
    if let Some(msg) = coverage_message(&latest, sent) {
        out.send(msg).await?;
    }
    Ok(())
}

/// The source's next error; never, for a source that has none. A client
/// that fell behind skips to the latest ones.
async fn next_error(errors: &mut Option<broadcast::Receiver<String>>) -> String {
    let Some(rx) = errors else {
        return std::future::pending().await;
    };
    loop {
        match rx.recv().await {
            Ok(message) => return message,
            Err(broadcast::error::RecvError::Lagged(_)) => continue,
            Err(broadcast::error::RecvError::Closed) => return std::future::pending().await,
        }
    }
}

/// Resolves once the daemon stops (never, if no one can stop it).
async fn stopped(stopping: &mut watch::Receiver<bool>) {
    if stopping.wait_for(|stop| *stop).await.is_err() {
        std::future::pending::<()>().await;
    }
}

/// PLAN for the latest snapshot: full, or a delta against what this
/// client has. Counts the versions it never saw.
fn plan_message(latest: &Arc<Snapshot>, sent: &mut Sent, session: &str) -> String {
    if let Some(prev) = &sent.plan {
        sent.skipped += latest.version.saturating_sub(prev.version + 1);
    }
    let msg = match (&sent.plan, sent.watch.delta) {
        (Some(prev), true) => protocol::delta(latest, prev, session, sent.skipped),
        _ => protocol::plan(latest, session, sent.skipped),
    };
    if msg.len() > protocol::MAX_MESSAGE_BYTES {
        // Not sent: the next delta is against what the client does have.
        return protocol::error(&format!(
            "plan version {} is larger than {} bytes; use delta",
            latest.version,
            protocol::MAX_MESSAGE_BYTES
        ));
    }
    sent.plan = Some(latest.clone());
    msg
}

/// COVERAGE when this client wants it and has not had this version.
fn coverage_message(latest: &Snapshot, sent: &mut Sent) -> Option<String> {
    if !sent.watch.coverage || sent.coverage == latest.coverage_version {
        return None;
    }
    sent.coverage = latest.coverage_version;
    Some(protocol::coverage(latest))
}

const NEEDS_TOKEN: &str = "this listener needs a token: ?WATCH={\"token\":\"...\"}";

fn answer(
    cmd: Incoming,
    sent: &mut Sent,
    hub: &Hub,
    plans: &mut watch::Receiver<Arc<Snapshot>>,
) -> Vec<String> {
    let line = match cmd {
        Ok(line) => line,
        Err(complaint) => return vec![protocol::error(&complaint)],
    };
    if line.trim().is_empty() {
        return Vec::new();
    }
    let command = match protocol::parse(&line, &sent.watch) {
        Err(e) => return vec![protocol::error(&e)],
        Ok(c) => c,
    };
    if let Command::Watch {
        token: Some(token), ..
    } = &command
    {
        match hub.access(token) {
            Access::None if sent.access == Access::None => {
                return vec![protocol::refused(401, "wrong token")];
            }
            a => sent.access = sent.access.max(a),
        }
    }
    if sent.access == Access::None && command != Command::Version {
        return vec![protocol::refused(401, NEEDS_TOKEN)];
    }
    match command {
        Command::Version => vec![protocol::version(&hub.session)],
        Command::Devices => vec![devices(&hub.status.borrow())],
        Command::Suggest => vec![protocol::suggest(&hub.ask_suggestions())],
        Command::Scanner(None) => {
            vec![protocol::scanner(
                *hub.control.borrow(),
                hub.status.borrow().scanner,
            )]
        }
        Command::Scanner(Some(_)) if sent.access < Access::Control => {
            vec![protocol::refused(403, WATCH_ONLY)]
        }
        Command::Scanner(Some(c)) => match hub.command(c) {
            Ok(state) => vec![protocol::scanner(c, state)],
            Err(e) => vec![protocol::error(&e)],
        },
        Command::Poll => {
            let latest = plans.borrow().clone();
            vec![protocol::plan(&latest, &hub.session, sent.skipped)]
        }
        Command::Watch {
            watch,
            since,
            session,
            ..
        } => {
            let was = sent.watch.enable;
            sent.watch = watch;
            if let Some(v) = since {
                // Another session's version 5 is not this one's: a whole plan.
                let ours = session.as_deref() == Some(hub.session.as_str());
                sent.plan = if ours { hub.version(v) } else { None };
            }
            let mut out = vec![protocol::watch(&sent.watch)];
            if sent.watch.enable && !was {
                // The current state at once, then changes.
                let latest = plans.borrow_and_update().clone();
                if sent.watch.plan {
                    out.push(plan_message(&latest, sent, &hub.session));
                }
                if sent.watch.status {
                    out.push(protocol::status(&hub.status.borrow()));
                }
                out.extend(coverage_message(&latest, sent));
            }
            out
        }
    }
}

fn devices(s: &Status) -> String {
    let driver = match s.files_taken {
        Some(_) => "watched folder of setup files",
        None => "GeoCOM + Fenestra streaming",
    };
    let mut v = serde_json::json!({
        "class": "DEVICES",
        "devices": [{
            "class": "DEVICE",
            "path": s.address,
            "driver": driver,
            "state": s.scanner,
            "error": s.error,
            "setup": s.setup,
            "setups_done": s.setups_done,
            "frames": s.frames,
            "reconnects": s.reconnects,
            "files_taken": s.files_taken,
            "files_failed": s.files_failed,
        }]
    })
    .to_string();
    v.push('\n');
    v
}
