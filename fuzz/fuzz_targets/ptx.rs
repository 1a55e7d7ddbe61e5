//! Arbitrary bytes through the PTX reader: errors are fine, panics,
//! hangs and unbounded allocations are not.
#![no_main]

use fenestra::io::{from_reader, Format, Origin};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(mut reader) = from_reader(Format::Ptx, std::io::Cursor::new(data.to_vec()), Origin::new("fuzz"), None) else {
        return;
    };
    while let Ok(Some(_)) = reader.next_batch() {}
});
