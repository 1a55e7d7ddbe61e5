//! The scanner is outside data too: a "scanner" on 127.0.0.1:0 that
//! answers the link's requests with arbitrary replies (huge counts, setup
//! ids out of range, NaN, garbage bytes, stray frames, silence, hang-ups).
//! Whatever it says, the link ends by itself with a result or a reason,
//! never a panic, an abort or a hang.

use std::time::Duration;

use fenestra::scanner::frame::{Frame, FramePoint};
use fenestra::scanner::geocom::Line;
use fenestra::scanner::link::{self, LinkConfig, LinkCounters};
use proptest::prelude::*;
use tokio::io::{AsyncBufReadExt, AsyncWriteExt, BufReader};
use tokio::net::TcpListener;

#[derive(Debug, Clone)]
enum Reply {
    /// RC 0 with these values.
    Values(Vec<String>),
    /// An error return code.
    Refused(u32),
    Garbage(Vec<u8>),
    /// A point frame, then the values.
    Frame {
        setup: u16,
        seq: u32,
        then: Vec<String>,
    },
    Silence,
    HangUp,
}

fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        (0u32..8).prop_map(|v| v.to_string()),
        Just(u32::MAX.to_string()),
        Just(u64::MAX.to_string()),
        Just("1e30".to_string()),
        Just("-7".to_string()),
        Just("NaN".to_string()),
        Just("65536".to_string()),
        Just("0.5".to_string()),
        "[a-z\"]{0,6}",
    ]
}

fn reply() -> impl Strategy<Value = Reply> {
    let values = || prop::collection::vec(value(), 0..9);
    prop_oneof![
        6 => values().prop_map(Reply::Values),
        1 => prop_oneof![Just(1u32), Just(13), Just(31000)].prop_map(Reply::Refused),
        1 => prop::collection::vec(any::<u8>(), 0..64).prop_map(Reply::Garbage),
        1 => (0u16..3, 0u32..4, values()).prop_map(|(setup, seq, then)| Reply::Frame { setup, seq, then }),
        1 => Just(Reply::Silence),
        1 => Just(Reply::HangUp),
    ]
}

fn answer(line: &str, reply: &Reply) -> Option<Vec<u8>> {
    let trid = match Line::parse(line.trim_end()) {
        Ok(Line::Request { trid, .. }) => trid.unwrap_or(0),
        _ => 0,
    };
    let values_line = |rc: u32, values: &[String]| {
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
    match reply {
        Reply::Values(v) => Some(values_line(0, v)),
        Reply::Refused(rc) => Some(values_line(*rc, &[])),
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
            out.extend(values_line(0, then));
            Some(out)
        }
        Reply::Silence => Some(Vec::new()),
        Reply::HangUp => None,
    }
}

/// Serves `replies` in order over as many connections as the link makes,
/// then hangs up on every new one; or, `again`, all of them on each.
async fn hostile(listener: TcpListener, replies: Vec<Reply>, again: bool) {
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
            match answer(&line, reply) {
                Some(bytes) => {
                    if write.write_all(&bytes).await.is_err() {
                        break;
                    }
                }
                None => break,
            }
        }
    }
}

type Ended = Result<Result<usize, link::LinkError>, tokio::task::JoinError>;

/// Runs the link against a hostile scanner serving `replies`; fails the
/// test if the link does not end by itself.
fn link_against(replies: Vec<Reply>, again: bool) -> Ended {
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let ended = runtime.block_on(async move {
        let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
        let address = format!("tcp://{}", listener.local_addr().unwrap());
        tokio::spawn(hostile(listener, replies, again));
        let config = LinkConfig {
            reply_timeout: Duration::from_millis(100),
            idle: Duration::from_millis(20),
            max_backoff: Duration::from_millis(10),
            max_attempts: 3,
            ..LinkConfig::new(address)
        };
        let (tx, mut rx) = tokio::sync::mpsc::channel(16);
        tokio::spawn(async move { while rx.recv().await.is_some() {} });
        let counters = std::sync::Arc::new(LinkCounters::default());
        let task = tokio::spawn(link::run(config, tx, counters));
        tokio::time::timeout(Duration::from_secs(30), task).await
    });
    ended.expect("the link ends by itself")
}

/// The handshake of a streaming scanner, up to its scan setup.
fn handshake(setup: &[&str]) -> Vec<Reply> {
    let values = |v: &[&str]| Reply::Values(v.iter().map(|s| s.to_string()).collect());
    vec![
        values(&[]),
        values(&["\"HOSTILE\""]),
        values(&["1"]),
        values(&[]),
        values(setup),
    ]
}

#[test]
fn a_huge_frame_count_is_a_reason_not_an_allocation() {
    let mut replies = handshake(&["0", "0", "0", "0", "1.5", "0"]);
    replies.push(Reply::Values(vec!["0".into(), u64::MAX.to_string()]));
    let err = link_against(replies, true)
        .unwrap()
        .unwrap_err()
        .to_string();
    assert!(err.contains("frames (at most 16777216)"), "{err}");
}

#[test]
fn a_setup_id_beyond_16_bits_is_refused() {
    let replies = handshake(&["4294967295", "0", "0", "0", "1.5", "0"]);
    let err = link_against(replies, true)
        .unwrap()
        .unwrap_err()
        .to_string();
    assert!(err.contains("malformed scan setup"), "{err}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn whatever_the_scanner_says_the_link_ends_with_a_reason(
        replies in prop::collection::vec(reply(), 0..40)
    ) {
        let joined = link_against(replies, false);
        prop_assert!(joined.is_ok(), "the link task panicked: {joined:?}");
    }
}
