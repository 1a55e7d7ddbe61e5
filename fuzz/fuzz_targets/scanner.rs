//! Arbitrary bytes through the scanner stream decoder, fed in two pieces:
//! no panic, and every byte is accounted for.
#![no_main]

use bytes::BytesMut;
use fenestra::scanner::Decoder;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut d = Decoder::new();
    let mut buf = BytesMut::new();
    let cut = data.first().map_or(0, |b| usize::from(*b)).min(data.len());
    for part in [&data[..cut], &data[cut..]] {
        buf.extend_from_slice(part);
        while d.next(&mut buf).is_some() {}
    }
    assert_eq!(d.stats().bytes + buf.len() as u64, data.len() as u64);
});
