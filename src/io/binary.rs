//! Shared machinery of the binary formats (PLY, PCD): typed scalars and a
//! body reader that knows its byte offset, so a truncated file is reported
//! at the byte where it ends.

use std::io::Read;

use super::error::{FileError, Origin};
use super::text::Lines;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
    F32,
    F64,
}

impl Scalar {
    pub fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::I64 | Scalar::U64 | Scalar::F64 => 8,
        }
    }

    pub fn is_float(self) -> bool {
        matches!(self, Scalar::F32 | Scalar::F64)
    }

    /// Decodes the value at the start of `b` (which holds at least `size()`
    /// bytes).
    pub fn decode(self, b: &[u8], big_endian: bool) -> f64 {
        macro_rules! get {
            ($t:ty, $n:expr) => {{
                let mut a = [0u8; $n];
                a.copy_from_slice(&b[..$n]);
                if big_endian {
                    <$t>::from_be_bytes(a) as f64
                } else {
                    <$t>::from_le_bytes(a) as f64
                }
            }};
        }
        match self {
            Scalar::I8 => b[0] as i8 as f64,
            Scalar::U8 => b[0] as f64,
            Scalar::I16 => get!(i16, 2),
            Scalar::U16 => get!(u16, 2),
            Scalar::I32 => get!(i32, 4),
            Scalar::U32 => get!(u32, 4),
            Scalar::I64 => get!(i64, 8),
            Scalar::U64 => get!(u64, 8),
            Scalar::F32 => get!(f32, 4),
            Scalar::F64 => get!(f64, 8),
        }
    }
}

/// Reads a binary body that follows a text header: first the bytes the
/// header reader had buffered, then the stream.
pub struct Body<R> {
    prefix: Vec<u8>,
    prefix_pos: usize,
    inner: R,
    origin: Origin,
    /// Absolute file offset of the next byte.
    offset: u64,
}

impl<R: Read> Body<R> {
    pub fn new(prefix: Vec<u8>, inner: R, origin: Origin, offset: u64) -> Body<R> {
        Body {
            prefix,
            prefix_pos: 0,
            inner,
            origin,
            offset,
        }
    }

    /// The body after a text header read by `lines`, from the first byte
    /// past it.
    pub fn after(lines: Lines<R>, origin: &Origin) -> Body<R> {
        let (rest, inner, consumed) = lines.into_rest();
        Body::new(rest, inner, origin.clone(), consumed)
    }

    pub fn offset(&self) -> u64 {
        self.offset
    }

    /// Fills `buf` completely or reports where the file ended and what was
    /// being read.
    pub fn read_exact(&mut self, buf: &mut [u8], what: &str) -> Result<(), FileError> {
        let mut got = 0;
        while got < buf.len() {
            let n = if self.prefix_pos < self.prefix.len() {
                let n = (self.prefix.len() - self.prefix_pos).min(buf.len() - got);
                buf[got..got + n]
                    .copy_from_slice(&self.prefix[self.prefix_pos..self.prefix_pos + n]);
                self.prefix_pos += n;
                n
            } else {
                match self.inner.read(&mut buf[got..]) {
                    Ok(n) => n,
                    Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                    Err(e) => return Err(self.origin.io(e)),
                }
            };
            if n == 0 {
                return Err(self.origin.at_byte(
                    self.offset + got as u64,
                    format!("file ends {} bytes short of {what}", buf.len() - got),
                ));
            }
            got += n;
        }
        self.offset += buf.len() as u64;
        Ok(())
    }

    /// Reads `len` bytes into a new buffer, growing it as data arrives so a
    /// corrupt length cannot allocate more than the file holds.
    pub fn read_vec(&mut self, len: u64, what: &str) -> Result<Vec<u8>, FileError> {
        const STEP: u64 = 1 << 24;
        let mut out = Vec::new();
        while (out.len() as u64) < len {
            let n = (len - out.len() as u64).min(STEP) as usize;
            let start = out.len();
            out.resize(start + n, 0);
            self.read_exact(&mut out[start..], what)?;
        }
        Ok(out)
    }
}
