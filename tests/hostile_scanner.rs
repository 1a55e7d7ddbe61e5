//! The scanner is outside data too: a hostile "scanner" on 127.0.0.1:0
//! (src/scanner/hostile.rs) answers the link's requests with arbitrary
//! replies. Whatever it says, the link ends by itself with a result or a
//! reason, never a panic, an abort or a hang. `fuzz/` drives the same
//! harness from a fuzzer's bytes.

use std::time::Duration;

use fenestra::scanner::hostile::{Ended, Reply, link_against};
use proptest::prelude::*;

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

fn ended(replies: Vec<Reply>, again: bool) -> Ended {
    link_against(replies, again, Duration::from_secs(30)).expect("the link ends by itself")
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
    let err = ended(replies, true).unwrap().unwrap_err().to_string();
    assert!(err.contains("frames (at most 16777216)"), "{err}");
}

#[test]
fn a_setup_id_beyond_16_bits_is_refused() {
    let replies = handshake(&["4294967295", "0", "0", "0", "1.5", "0"]);
    let err = ended(replies, true).unwrap().unwrap_err().to_string();
    assert!(err.contains("malformed scan setup"), "{err}");
}

#[test]
fn a_fuzzers_bytes_become_replies() {
    let replies = Reply::decode(b"\x00a,1\xff\x02\x00\x01\xff\x05");
    assert!(matches!(&replies[0], Reply::Values(v) if v == &["a", "1"]));
    assert!(matches!(&replies[1], Reply::Garbage(b) if b == &[0, 1]));
    assert!(matches!(replies[2], Reply::HangUp));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn whatever_the_scanner_says_the_link_ends_with_a_reason(
        replies in prop::collection::vec(reply(), 0..40)
    ) {
        let joined = ended(replies, false);
        prop_assert!(joined.is_ok(), "the link task panicked: {joined:?}");
    }
}
