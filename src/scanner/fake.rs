//! The fake scanner: a GeoCOM instrument with the streaming extension
//! (protocol/scanner.md) serving recorded or simulated setups, with fault
//! injection for tests. Each connection is one task; the scan itself is
//! shared, so a client that reconnects finds it where it left it.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use bytes::BytesMut;
use futures_util::FutureExt;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt};
use tokio::net::TcpListener;

use super::codec::{Decoder, Message};
use super::frame::{Frame, FramePoint, MAX_POINTS};
use super::geocom::{Line, double, string};
use super::polar::Station;
use super::rpc;

pub struct FakeSetup {
    pub id: u16,
    pub station: Station,
    /// In sweep order.
    pub points: Vec<FramePoint>,
}

/// Faults to inject, for tests.
#[derive(Debug, Clone, Default)]
pub struct Faults {
    /// Fraction of frames not sent (the client sees a sequence gap).
    pub drop: f64,
    /// Fraction of frame bytes with a flipped bit.
    pub corrupt: f64,
    /// Probability per frame of random bytes before it.
    pub garbage: f64,
    /// Close each connection after this many frames.
    pub close_after: Option<u64>,
    /// Stall once per connection after this many frames, for this long.
    pub stall: Option<(u64, Duration)>,
    /// A plain GeoCOM instrument: no streaming extension.
    pub plain: bool,
}

impl Faults {
    /// A frame's bytes onto `out` as these faults send them: random bytes
    /// before it, the frame dropped, or bits flipped in it.
    fn apply(&self, frame: &[u8], rng: &mut Pcg64Mcg, out: &mut Vec<u8>) {
        if self.garbage > 0.0 && rng.random::<f64>() < self.garbage {
            let n = rng.random_range(1..64);
            out.extend((0..n).map(|_| rng.random::<u8>()));
        }
        if self.drop > 0.0 && rng.random::<f64>() < self.drop {
            return;
        }
        let start = out.len();
        out.extend_from_slice(frame);
        if self.corrupt > 0.0 {
            for b in &mut out[start..] {
                if rng.random::<f64>() < self.corrupt {
                    *b ^= 1 << rng.random_range(0..8);
                }
            }
        }
    }
}

/// Points (or measurements) sent on a schedule at `rate` per second, not
/// with a sleep per frame: timer granularity then costs no rate.
struct Pace {
    rate: Option<f64>,
    started: tokio::time::Instant,
    done: f64,
}

impl Pace {
    fn from_now(rate: Option<f64>) -> Pace {
        Pace {
            rate,
            started: tokio::time::Instant::now(),
            done: 0.0,
        }
    }

    /// Waits until `units` more are due; at once without a rate.
    async fn after(&mut self, units: f64) {
        if let Some(rate) = self.rate {
            self.done += units;
            tokio::time::sleep_until(self.started + Duration::from_secs_f64(self.done / rate))
                .await;
        }
    }
}

#[derive(Debug, Clone)]
pub struct FakeConfig {
    pub faults: Faults,
    /// Points per second; `None` is as fast as the link takes them.
    pub rate: Option<f64>,
    pub seed: u64,
    pub name: String,
    pub serial: u32,
    /// Points per frame (1..=4096): small frames survive a noisy line.
    pub points_per_frame: usize,
}

impl Default for FakeConfig {
    fn default() -> Self {
        FakeConfig {
            faults: Faults::default(),
            rate: None,
            seed: 1,
            name: "FENESTRA-FAKE".into(),
            serial: 123_456,
            points_per_frame: 1024,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ScanState {
    Idle = 0,
    Scanning = 1,
    Done = 2,
    Stopped = 3,
}

struct Shared {
    /// Index of the setup the instrument stands on.
    setup: usize,
    station: Station,
    state: ScanState,
    /// The current scan's points, framed as they are sent.
    sweep: Sweep,
    /// Frames sent live so far (the scan's progress).
    live: usize,
    /// Pointing and measurement state for the classic RPCs.
    hz: f64,
    v: f64,
    distance: Option<f64>,
    precision: usize,
}

pub struct FakeScanner {
    setups: Vec<FakeSetup>,
    /// Per setup, its beams by direction (built at the first measurement:
    /// only a plain instrument needs them): what a plain instrument turned
    /// to a direction measures.
    beams: Vec<std::sync::OnceLock<Beams>>,
    config: FakeConfig,
    shared: Mutex<Shared>,
    /// Connections so far: each draws its faults from its own stream.
    connections: std::sync::atomic::AtomicU64,
}

impl FakeScanner {
    pub fn new(setups: Vec<FakeSetup>, config: FakeConfig) -> Arc<FakeScanner> {
        let station = setups.first().map(|s| s.station).unwrap_or_default();
        Arc::new(FakeScanner {
            beams: setups.iter().map(|_| std::sync::OnceLock::new()).collect(),
            setups,
            config,
            connections: std::sync::atomic::AtomicU64::new(0),
            shared: Mutex::new(Shared {
                setup: 0,
                station,
                state: ScanState::Idle,
                sweep: Sweep::default(),
                live: 0,
                hz: 0.0,
                v: std::f64::consts::FRAC_PI_2,
                distance: None,
                precision: 15,
            }),
        })
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Shared> {
        // A panic elsewhere leaves the state usable for a fake instrument.
        self.shared.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Accepts connections until the listener fails; one task each.
    pub async fn serve(self: Arc<Self>, listener: TcpListener) -> std::io::Result<()> {
        loop {
            let (stream, peer) = listener.accept().await?;
            let _ = stream.set_nodelay(true);
            let me = self.clone();
            tokio::spawn(async move {
                if let Err(e) = me.connection(stream).await {
                    tracing::debug!("fake scanner: {peer}: {e}");
                }
            });
        }
    }

    /// Serves one byte stream (a TCP connection, or a pty's master) until
    /// it closes.
    pub async fn connection<S: AsyncRead + AsyncWrite + Unpin>(
        self: Arc<Self>,
        mut stream: S,
    ) -> std::io::Result<()> {
        let n = self
            .connections
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let mut rng =
            Pcg64Mcg::seed_from_u64(self.config.seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ n);
        let mut decoder = Decoder::new();
        let mut inbuf = BytesMut::with_capacity(4096);
        let mut queue: VecDeque<(usize, usize)> = VecDeque::new();
        let mut sent = 0u64;
        let mut stalled = false;
        let mut pace = Pace::from_now(self.config.rate);
        let mut out = Vec::new();
        loop {
            // Requests first, then one frame, so replies are never starved.
            while let Some(msg) = decoder.next(&mut inbuf) {
                if let Message::Line(line) = msg {
                    // A plain instrument measures at its own pace too.
                    if matches!(&line, Line::Request { rpc, .. } if *rpc == rpc::BAP_MEAS_DISTANCE_ANGLE)
                    {
                        pace.after(1.0).await;
                    }
                    out.clear();
                    self.answer(line, &mut queue, &mut out);
                    stream.write_all(&out).await?;
                }
            }
            let next = self.next_frame(&mut queue);
            let Some((bytes, points)) = next else {
                // Nothing to send: wait for a request.
                let n = stream.read_buf(&mut inbuf).await?;
                if n == 0 {
                    return Ok(());
                }
                continue;
            };
            pace.after(points as f64).await;
            let f = &self.config.faults;
            if let Some((after, pause)) = f.stall
                && !stalled
                && sent >= after
            {
                stalled = true;
                tokio::time::sleep(pause).await;
            }
            out.clear();
            f.apply(&bytes, &mut rng, &mut out);
            stream.write_all(&out).await?;
            sent += 1;
            if f.close_after.is_some_and(|n| sent >= n) {
                return Ok(());
            }
            // Take in whatever requests arrived meanwhile, without waiting.
            match stream.read_buf(&mut inbuf).now_or_never() {
                Some(Ok(0)) => return Ok(()),
                Some(Err(e)) => return Err(e),
                Some(Ok(_)) | None => {}
            }
        }
    }

    /// The next frame to send: resends first, then the live scan.
    fn next_frame(&self, queue: &mut VecDeque<(usize, usize)>) -> Option<(Vec<u8>, usize)> {
        let mut s = self.lock();
        while let Some((from, to)) = queue.front_mut() {
            if *from >= *to || *from >= s.sweep.frames() {
                queue.pop_front();
                continue;
            }
            let i = *from;
            *from += 1;
            if i >= s.live {
                s.live = i + 1;
                if s.live == s.sweep.frames() && s.state == ScanState::Scanning {
                    s.state = ScanState::Done;
                }
            }
            let sweep = s.sweep.clone();
            drop(s);
            return Some(sweep.frame(i, &self.setups));
        }
        None
    }

    fn start_scan(&self, s: &mut Shared, window: [f64; 4]) {
        let setup = &self.setups[s.setup];
        let [hz0, hz1, v0, v1] = window;
        let inside = |p: &FramePoint| p.hz >= hz0 && p.hz <= hz1 && p.v >= v0 && p.v <= v1;
        let selected = (0u32..)
            .zip(&setup.points)
            .filter(|(_, p)| inside(p))
            .map(|(k, _)| k)
            .collect();
        s.sweep = Sweep {
            setup: s.setup,
            selected: Arc::new(selected),
            per_frame: self.config.points_per_frame.clamp(1, MAX_POINTS),
        };
        s.live = 0;
        s.state = if s.sweep.frames() == 0 {
            ScanState::Done
        } else {
            ScanState::Scanning
        };
    }

    /// The nearest recorded measurement to where the telescope points.
    /// What the instrument, turned to its current direction, measures:
    /// the recorded beam nearest that direction, if one is near enough.
    fn measure(&self, s: &Shared) -> Option<f64> {
        let setup = self.setups.get(s.setup)?;
        let beams = self
            .beams
            .get(s.setup)?
            .get_or_init(|| Beams::new(&setup.points));
        let k = beams.nearest(s.hz, s.v)?;
        setup.points.get(k)?.distance
    }

    fn answer(&self, line: Line, queue: &mut VecDeque<(usize, usize)>, out: &mut Vec<u8>) {
        let (rpc, trid, crc, params) = match line {
            Line::Abort => {
                out.extend_from_slice(Line::AbortAnswer.encode(false).as_bytes());
                return;
            }
            Line::Request {
                rpc,
                trid,
                crc,
                params,
            } => (rpc, trid.unwrap_or(0), crc, params),
            _ => return,
        };
        let with_crc = crc.is_some();
        let (rc_com, rc, values) = if crc == Some(false) {
            (rpc::COM_SRVR_RX_CHECKSUM_ERROR, 0, Vec::new())
        } else {
            let (rc, values) = self.call(rpc, &params, queue);
            if rc == rpc::COM_PROC_UNAVAIL {
                (rpc::COM_PROC_UNAVAIL, rc, Vec::new())
            } else {
                (0, rc, values)
            }
        };
        let reply = Line::Reply {
            rc_com,
            trid,
            crc: None,
            rc,
            values,
        };
        out.extend_from_slice(reply.encode(with_crc).as_bytes());
    }

    fn call(
        &self,
        rpc_no: u32,
        params: &[String],
        queue: &mut VecDeque<(usize, usize)>,
    ) -> (u32, Vec<String>) {
        let mut s = self.lock();
        let args = Args(params);
        if let Some(reply) = self.geocom(rpc_no, &args, &mut s) {
            return reply;
        }
        if self.config.faults.plain {
            return (rpc::COM_PROC_UNAVAIL, vec![]);
        }
        self.extension(rpc_no, &args, &mut s, queue)
    }

    /// The plain GeoCOM calls any instrument answers; `None` for others.
    fn geocom(&self, rpc_no: u32, args: &Args, s: &mut Shared) -> Option<(u32, Vec<String>)> {
        Some(match rpc_no {
            rpc::COM_NULL_PROC => ok(vec![]),
            rpc::COM_SET_DOUBLE_PRECISION => match args.num(0) {
                Some(p) if (0.0..=15.0).contains(&p) => {
                    s.precision = p as usize;
                    ok(vec![])
                }
                _ => (rpc::GRC_IVPARAM, vec![]),
            },
            rpc::COM_GET_DOUBLE_PRECISION => ok(vec![s.precision.to_string()]),
            rpc::COM_GET_SW_VERSION | rpc::CSV_GET_SW_VERSION => {
                ok(vec!["1".into(), "0".into(), "0".into()])
            }
            rpc::CSV_GET_INSTRUMENT_NO => ok(vec![self.config.serial.to_string()]),
            rpc::CSV_GET_INSTRUMENT_NAME => ok(vec![string(&self.config.name)]),
            rpc::BAP_MEAS_DISTANCE_ANGLE => {
                s.distance = self.measure(s);
                match s.distance {
                    Some(dist) => ok(vec![
                        s.double(s.hz),
                        s.double(s.v),
                        s.double(dist),
                        args.0.first().cloned().unwrap_or_else(|| "0".into()),
                    ]),
                    None => (rpc::TMC_DIST_ERROR, vec![]),
                }
            }
            rpc::AUT_MAKE_POSITIONING => match (args.num(0), args.num(1)) {
                (Some(hz), Some(v)) => {
                    s.hz = hz.rem_euclid(std::f64::consts::TAU);
                    s.v = v;
                    s.distance = None;
                    ok(vec![])
                }
                _ => (rpc::GRC_IVPARAM, vec![]),
            },
            _ => return self.theodolite(rpc_no, args, s),
        })
    }

    /// The theodolite's calls (TMC): angles, the measured distance, the
    /// coordinate and the station; `None` for others.
    fn theodolite(&self, rpc_no: u32, args: &Args, s: &mut Shared) -> Option<(u32, Vec<String>)> {
        Some(match rpc_no {
            rpc::TMC_GET_ANGLE5 => ok(vec![s.double(s.hz), s.double(s.v)]),
            rpc::TMC_GET_ANGLE1 => ok(vec![
                s.double(s.hz),
                s.double(s.v),
                s.double(1e-5),
                "0".into(),
                "0".into(),
                "0".into(),
                s.double(1e-5),
                "0".into(),
                "0".into(),
            ]),
            rpc::TMC_DO_MEASURE => match args.num(0).map(|p| p as u32) {
                Some(0 | 3) => {
                    s.distance = None;
                    ok(vec![])
                }
                Some(_) => {
                    s.distance = self.measure(s);
                    ok(vec![])
                }
                None => (rpc::GRC_IVPARAM, vec![]),
            },
            rpc::TMC_GET_SIMPLE_MEA => match s.distance {
                Some(dist) => ok(vec![s.double(s.hz), s.double(s.v), s.double(dist)]),
                None => (
                    rpc::TMC_ANGLE_OK,
                    vec![s.double(s.hz), s.double(s.v), "0".into()],
                ),
            },
            rpc::TMC_GET_COORDINATE => match s.distance {
                Some(dist) => {
                    let p = s.station.project(s.hz, s.v, dist);
                    let c: Vec<String> = p.iter().map(|v| s.double(*v)).collect();
                    ok(vec![
                        c[0].clone(),
                        c[1].clone(),
                        c[2].clone(),
                        "0".into(),
                        c[0].clone(),
                        c[1].clone(),
                        c[2].clone(),
                        "0".into(),
                    ])
                }
                None => (rpc::TMC_ANGLE_OK, vec!["0".into(); 8]),
            },
            rpc::TMC_GET_STATION => {
                let st = s.station;
                ok(vec![
                    s.double(st.e0),
                    s.double(st.n0),
                    s.double(st.h0),
                    s.double(st.hi),
                ])
            }
            rpc::TMC_SET_STATION => set_station(args, s),
            _ => return None,
        })
    }

    /// The streaming extension's calls (protocol/scanner.md).
    fn extension(
        &self,
        rpc_no: u32,
        args: &Args,
        s: &mut Shared,
        queue: &mut VecDeque<(usize, usize)>,
    ) -> (u32, Vec<String>) {
        match rpc_no {
            rpc::FEN_GET_EXTENSION => ok(vec![
                "1".into(),
                "0".into(),
                super::frame::MAX_FRAME.to_string(),
                MAX_POINTS.to_string(),
            ]),
            rpc::FEN_SET_SCAN_SETUP => {
                let id = args.num(0);
                match id.and_then(|id| self.setups.iter().position(|x| f64::from(x.id) == id)) {
                    Some(i) => {
                        s.setup = i;
                        s.station = self.setups[i].station;
                        s.state = ScanState::Idle;
                        ok(vec![])
                    }
                    None => (rpc::GRC_IVPARAM, vec![]),
                }
            }
            rpc::FEN_GET_SCAN_SETUP => {
                let st = s.station;
                let id = self.setups.get(s.setup).map_or(0, |x| x.id);
                ok(vec![
                    id.to_string(),
                    s.double(st.e0),
                    s.double(st.n0),
                    s.double(st.h0),
                    s.double(st.hi),
                    s.double(st.orientation),
                ])
            }
            rpc::FEN_START_SCAN => {
                let w = [args.num(0), args.num(1), args.num(2), args.num(3)];
                let window = match w {
                    [Some(a), Some(b), Some(c), Some(e)] => [a, b, c, e],
                    _ => [0.0, std::f64::consts::TAU, 0.0, std::f64::consts::PI],
                };
                if s.state == ScanState::Scanning {
                    return (rpc::GRC_SYSBUSY, vec![]);
                }
                self.start_scan(s, window);
                queue.clear();
                queue.push_back((0, s.sweep.frames()));
                ok(vec!["0".into(), s.sweep.frames().to_string()])
            }
            rpc::FEN_STOP_SCAN => {
                if s.state == ScanState::Scanning {
                    s.state = ScanState::Stopped;
                }
                queue.clear();
                ok(vec![s.live.saturating_sub(1).to_string()])
            }
            rpc::FEN_GET_SCAN_STATUS => self.scan_status(s),
            rpc::FEN_RESEND => match (args.num(0), args.num(1)) {
                (Some(from), Some(to)) if from >= 0.0 && to >= from => {
                    let (from, to) = (
                        from as usize,
                        (to as usize).saturating_add(1).min(s.sweep.frames()),
                    );
                    queue.push_front((from, to));
                    ok(vec![to.saturating_sub(from).to_string()])
                }
                _ => (rpc::GRC_IVPARAM, vec![]),
            },
            _ => (rpc::COM_PROC_UNAVAIL, vec![]),
        }
    }

    /// FEN_GetScanStatus: state, setup, points and frames sent, progress,
    /// last frame, frames in all, setups left.
    fn scan_status(&self, s: &Shared) -> (u32, Vec<String>) {
        let points = s.sweep.points_before(s.live);
        let progress = match s.sweep.frames() {
            0 => 0.0,
            frames => s.live as f64 / frames as f64,
        };
        let last = if s.live == 0 { -1 } else { s.live as i64 - 1 };
        let remaining = self.setups.len() - s.setup - 1;
        let id = self.setups.get(s.setup).map_or(0, |x| x.id);
        ok(vec![
            (s.state as u32).to_string(),
            id.to_string(),
            points.to_string(),
            s.live.to_string(),
            s.double(progress),
            last.to_string(),
            s.sweep.frames().to_string(),
            remaining.to_string(),
        ])
    }
}

/// A scan's points (indices into its setup's), framed as sent. Frames
/// are encoded when sent, as an instrument measures them, not all at the
/// scan's start: the first frame goes out at once, and resends encode the
/// same bytes again.
#[derive(Clone, Default)]
struct Sweep {
    setup: usize,
    selected: Arc<Vec<u32>>,
    per_frame: usize,
}

impl Sweep {
    fn frames(&self) -> usize {
        self.selected.len().div_ceil(self.per_frame.max(1))
    }

    /// Points in the frames before frame `k`.
    fn points_before(&self, k: usize) -> usize {
        (k * self.per_frame).min(self.selected.len())
    }

    /// Frame `k`'s bytes and its points.
    fn frame(&self, k: usize, setups: &[FakeSetup]) -> (Vec<u8>, usize) {
        let setup = &setups[self.setup];
        let indices = &self.selected[self.points_before(k)..self.points_before(k + 1)];
        let mut bytes = Vec::new();
        Frame {
            setup: setup.id,
            seq: k as u32,
            timestamp_us: k as u64 * 1000,
            points: indices.iter().map(|&i| setup.points[i as usize]).collect(),
        }
        .encode(&mut bytes);
        (bytes, indices.len())
    }
}

impl Shared {
    /// A double as replies write it, at the precision set.
    fn double(&self, v: f64) -> String {
        double(v, self.precision)
    }
}

/// A request's parameters.
struct Args<'a>(&'a [String]);

impl Args<'_> {
    /// Parameter `i` as a number, if it is one.
    fn num(&self, i: usize) -> Option<f64> {
        self.0.get(i).and_then(|p| p.trim().parse::<f64>().ok())
    }
}

/// A reply of return code OK.
fn ok(values: Vec<String>) -> (u32, Vec<String>) {
    (rpc::GRC_OK, values)
}

/// TMC_SetStation: not while a distance is held.
fn set_station(args: &Args, s: &mut Shared) -> (u32, Vec<String>) {
    if s.distance.is_some() {
        return (rpc::TMC_BUSY, vec![]);
    }
    match (args.num(0), args.num(1), args.num(2), args.num(3)) {
        (Some(e0), Some(n0), Some(h0), Some(hi)) => {
            s.station = Station {
                e0,
                n0,
                h0,
                hi,
                ..s.station
            };
            ok(vec![])
        }
        _ => (rpc::GRC_IVPARAM, vec![]),
    }
}

/// A setup's beams indexed by their unit direction vectors.
struct Beams {
    tree: Option<kiddo::ImmutableKdTree<f64, 3>>,
    /// Squared chord beyond which no beam went that way (outside the
    /// recorded sweep): three times the beams' typical spacing.
    reach: f64,
}

impl Beams {
    fn new(points: &[FramePoint]) -> Beams {
        let dirs: Vec<[f64; 3]> = points.iter().map(|p| direction(p.hz, p.v)).collect();
        let tree = kiddo::ImmutableKdTree::new_from_slice(&dirs).ok();
        let mut spacing: Vec<f64> = match &tree {
            Some(t) => dirs
                .iter()
                .step_by((dirs.len() / 256).max(1))
                .filter_map(|d| {
                    const TWO: std::num::NonZero<usize> = std::num::NonZero::new(2).unwrap();
                    let two = t
                        .query(d)
                        .nearest_n::<kiddo::SquaredEuclidean<f64>>(TWO)
                        .execute();
                    two.get(1).map(|r| r.distance)
                })
                .collect(),
            None => Vec::new(),
        };
        spacing.sort_by(f64::total_cmp);
        let typical = spacing
            .get(spacing.len() / 2)
            .copied()
            .unwrap_or(0.0)
            .sqrt();
        // At least a hundredth of a degree, so duplicates do not shrink it to 0.
        let chord = (3.0 * typical).max(1e-4);
        Beams {
            tree,
            reach: chord * chord,
        }
    }

    fn nearest(&self, hz: f64, v: f64) -> Option<usize> {
        let hit = self
            .tree
            .as_ref()?
            .query(&direction(hz, v))
            .nearest_one::<kiddo::SquaredEuclidean<f64>>()
            .execute();
        (hit.distance <= self.reach).then_some(hit.item as usize)
    }
}

/// The unit vector of a direction (Hz, V as zenith angle).
fn direction(hz: f64, v: f64) -> [f64; 3] {
    [v.sin() * hz.sin(), v.sin() * hz.cos(), v.cos()]
}
