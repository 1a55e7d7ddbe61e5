//! Recorded sessions, in the manner of gpsd's regression logs: the bytes a
//! client receives from the fake scanner for a scripted exchange, and what
//! they must decode to. `fixtures/sessions/` holds a few; the tests decode
//! them, and re-record them to catch any change in what goes on the wire.

use std::sync::Arc;

use serde::{Deserialize, Serialize};
use tokio::io::{AsyncReadExt, AsyncWriteExt};

use super::codec::{Decoder, Message};
use super::fake::{FakeConfig, FakeScanner, FakeSetup};
use super::geocom::Line;
use super::rpc;

/// The client's side of a session: identify, read the setup, scan.
pub fn script() -> Vec<Line> {
    [
        rpc::COM_NULL_PROC,
        rpc::CSV_GET_INSTRUMENT_NAME,
        rpc::FEN_GET_EXTENSION,
        rpc::FEN_GET_SCAN_SETUP,
        rpc::FEN_START_SCAN,
    ]
    .iter()
    .enumerate()
    .map(|(i, &rpc)| Line::Request {
        rpc,
        trid: Some(i as u16 + 1),
        crc: None,
        params: Vec::new(),
    })
    .collect()
}

/// Plays the script against a fake scanner serving `setups` and returns
/// every byte it sent. The whole script goes first, so the replies come
/// before the frames and the recording is the same every time.
pub async fn record(setups: Vec<FakeSetup>, mut config: FakeConfig) -> std::io::Result<Vec<u8>> {
    let per_frame = config.points_per_frame.max(1);
    let frames = setups
        .first()
        .map_or(0, |s| s.points.len().div_ceil(per_frame)) as u64;
    // The fake hangs up after the last frame: the end of the recording.
    config.faults.close_after = Some(frames);
    let scanner = FakeScanner::new(setups, config);
    let (mut client, server) = tokio::io::duplex(1 << 16);
    let request: String = script().iter().map(|l| l.encode(false)).collect();
    client.write_all(request.as_bytes()).await?;
    let fake = tokio::spawn(Arc::clone(&scanner).connection(server));
    let mut bytes = Vec::new();
    client.read_to_end(&mut bytes).await?;
    let _ = fake.await;
    Ok(bytes)
}

/// What a recording decodes to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Decoded {
    /// Replies, as they were written.
    pub lines: Vec<String>,
    /// Sequence numbers of the frames received whole.
    pub frames: Vec<u32>,
    pub points: u64,
    pub no_returns: u64,
    /// Sums of the decoded measurements (radians, metres), rounded to 1e-6.
    pub hz_sum: f64,
    pub distance_sum: f64,
    pub skipped_bytes: u64,
    pub crc_errors: u64,
    pub bad_lines: u64,
}

pub fn decode(bytes: &[u8]) -> Decoded {
    let mut d = Decoder::new();
    let mut buf = bytes::BytesMut::from(bytes);
    let mut out = Decoded {
        lines: Vec::new(),
        frames: Vec::new(),
        points: 0,
        no_returns: 0,
        hz_sum: 0.0,
        distance_sum: 0.0,
        skipped_bytes: 0,
        crc_errors: 0,
        bad_lines: 0,
    };
    while let Some(m) = d.next(&mut buf) {
        match m {
            Message::Line(l) => out.lines.push(l.encode(false).trim_end().to_string()),
            Message::Frame(f) => {
                out.frames.push(f.seq);
                for p in &f.points {
                    out.points += 1;
                    out.hz_sum += p.hz;
                    match p.distance {
                        Some(dist) => out.distance_sum += dist,
                        None => out.no_returns += 1,
                    }
                }
            }
        }
    }
    let round = |v: f64| (v * 1e6).round() / 1e6;
    out.hz_sum = round(out.hz_sum);
    out.distance_sum = round(out.distance_sum);
    let s = d.stats();
    out.skipped_bytes = s.skipped + buf.len() as u64;
    out.crc_errors = s.crc_errors;
    out.bad_lines = s.bad_lines;
    out
}
