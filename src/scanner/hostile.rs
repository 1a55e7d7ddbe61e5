//! A hostile scanner, for tests and fuzzing: it answers the link's
//! requests with whatever replies it is given (counts of any size, setup
//! ids out of range, NaN, garbage bytes, stray frames, silence, hang-ups),
//! so that the link can be shown to end by itself, with a result or a
//! reason, whatever an instrument says.

use std::sync::Arc;
use std::time::Duration;

use tokio::io::{AsyncBufReadExt, AsyncWriteExt, BufReader};
use tokio::net::TcpListener;

use super::frame::{Frame, FramePoint};
use super::geocom::Line;
use super::link::{self, LinkConfig, LinkCounters, LinkError};

/// One answer to one request.
#[derive(Debug, Clone)]
pub enum Reply {
    /// Return code 0 with these values.
    Values(Vec<String>),
    /// An error return code.
    Refused(u32),
    /// These bytes, as they are.
    Garbage(Vec<u8>),
    /// A point frame, then a reply with the values.
    Frame {
        setup: u16,
        seq: u32,
        then: Vec<String>,
    },
    /// Nothing at all.
    Silence,
    /// The connection is closed.
    HangUp,
}

impl Reply {
    /// Replies read from arbitrary bytes (a fuzzer's input): a byte picks
    /// the kind, the bytes after it its content, up to the next 0xFF.
    pub fn decode(data: &[u8]) -> Vec<Reply> {
        data.split(|b| *b == 0xFF)
            .filter_map(|chunk| {
                let (&kind, rest) = chunk.split_first()?;
                let text = || {
                    String::from_utf8_lossy(rest)
                        .split(',')
                        .map(str::to_string)
                        .collect::<Vec<_>>()
                };
                Some(match kind % 6 {
                    0 => Reply::Values(text()),
                    1 => Reply::Refused(u32::from(rest.first().copied().unwrap_or(1))),
                    2 => Reply::Garbage(rest.to_vec()),
                    3 => Reply::Frame {
                        setup: u16::from(rest.first().copied().unwrap_or(0) % 4),
                        seq: u32::from(rest.get(1).copied().unwrap_or(0)),
                        then: text(),
                    },
                    4 => Reply::Silence,
                    _ => Reply::HangUp,
                })
            })
            .collect()
    }

    /// The bytes answering `request`, or `None` to hang up.
    fn answer(&self, request: &str) -> Option<Vec<u8>> {
        let trid = match Line::parse(request.trim_end()) {
            Ok(Line::Request { trid, .. }) => trid.unwrap_or(0),
            _ => 0,
        };
        let reply = |rc: u32, values: &[String]| {
            Line::Reply {
                rc_com: 0,
                trid,
                crc: None,
                rc,
                values: values.to_vec(),
            }
            .encode(false)
            .into_bytes()
        };
        match self {
            Reply::Values(v) => Some(reply(0, v)),
            Reply::Refused(rc) => Some(reply(*rc, &[])),
            Reply::Garbage(bytes) => Some(bytes.clone()),
            Reply::Frame { setup, seq, then } => {
                let mut out = Vec::new();
                Frame {
                    setup: *setup,
                    seq: *seq,
                    timestamp_us: 0,
                    points: vec![FramePoint {
                        hz: 0.1,
                        v: 1.5,
                        distance: Some(5.0),
                        intensity: 0.5,
                    }],
                }
                .encode(&mut out);
                out.extend(reply(0, then));
                Some(out)
            }
            Reply::Silence => Some(Vec::new()),
            Reply::HangUp => None,
        }
    }
}

/// Serves `replies` in order over as many connections as the link makes,
/// then hangs up on every new one; or, `again`, all of them on each.
pub async fn serve(listener: TcpListener, replies: Vec<Reply>, again: bool) {
    let mut next = 0;
    loop {
        let Ok((stream, _)) = listener.accept().await else {
            return;
        };
        if again {
            next = 0;
        }
        let (read, mut write) = stream.into_split();
        let mut lines = BufReader::new(read).lines();
        while next < replies.len() {
            let Ok(Some(line)) = lines.next_line().await else {
                break;
            };
            // The link wakes the line with an empty one before requests.
            if line.trim().is_empty() {
                continue;
            }
            let reply = &replies[next];
            next += 1;
            let Some(bytes) = reply.answer(&line) else {
                break;
            };
            if write.write_all(&bytes).await.is_err() {
                break;
            }
        }
    }
}

/// How the link ended: its result, or the panic that ended its task.
pub type Ended = Result<Result<usize, LinkError>, tokio::task::JoinError>;

/// The link, with short timeouts and three attempts, against a hostile
/// scanner on 127.0.0.1:0 serving `replies`; `None` if it had not ended
/// after `limit`.
pub fn link_against(replies: Vec<Reply>, again: bool, limit: Duration) -> Option<Ended> {
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .ok()?;
    runtime.block_on(async move {
        let listener = TcpListener::bind("127.0.0.1:0").await.ok()?;
        let address = format!("tcp://{}", listener.local_addr().ok()?);
        tokio::spawn(serve(listener, replies, again));
        let config = LinkConfig {
            reply_timeout: Duration::from_millis(100),
            idle: Duration::from_millis(20),
            max_backoff: Duration::from_millis(10),
            max_attempts: 3,
            ..LinkConfig::new(address)
        };
        let (tx, mut rx) = tokio::sync::mpsc::channel(16);
        tokio::spawn(async move { while rx.recv().await.is_some() {} });
        let task = tokio::spawn(link::run(config, tx, Arc::new(LinkCounters::default())));
        tokio::time::timeout(limit, task).await.ok()
    })
}
