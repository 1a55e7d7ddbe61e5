//! The scanner link against replies made from the fuzzer's bytes: it must
//! end by itself, without a panic (src/scanner/hostile.rs).
#![no_main]

use std::time::Duration;

use fenestra::scanner::hostile::{Reply, link_against};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let ended = link_against(Reply::decode(data), false, Duration::from_secs(30));
    let ended = ended.expect("the link ends by itself");
    assert!(ended.is_ok(), "the link task panicked: {ended:?}");
});
