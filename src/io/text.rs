//! Shared machinery of the text formats (PTX, PTS, XYZ/CSV, ASCII PLY and
//! PCD): a line reader over a large reusable buffer, field splitting and
//! fast float parsing, with no allocation per line.

use std::io::Read;

use super::error::{FileError, Origin};

const CHUNK: usize = 1 << 20;
/// Longer lines are not point records: most likely a binary file read as text.
pub const MAX_LINE: usize = 64 * 1024;
/// A point record has at most this many fields we look at.
pub const MAX_FIELDS: usize = 16;

pub struct Lines<R> {
    inner: R,
    origin: Origin,
    buf: Vec<u8>,
    pos: usize,
    end: usize,
    eof: bool,
    line: u64,
    /// Bytes handed out as lines so far, newlines included.
    consumed: u64,
}

impl<R: Read> Lines<R> {
    pub fn new(inner: R, origin: Origin) -> Lines<R> {
        Lines {
            inner,
            origin,
            buf: vec![0; CHUNK],
            pos: 0,
            end: 0,
            eof: false,
            line: 0,
            consumed: 0,
        }
    }

    pub fn origin(&self) -> &Origin {
        &self.origin
    }

    /// Number of the line last returned (1-based).
    pub fn line_number(&self) -> u64 {
        self.line
    }

    pub fn bytes_consumed(&self) -> u64 {
        self.consumed
    }

    /// The next line's number (1-based) and text without its `\n` or
    /// `\r\n`, or `None` at the end.
    pub fn next_line(&mut self) -> Result<Option<(u64, &[u8])>, FileError> {
        Ok(self.next_span()?.map(|(a, b)| (self.line, &self.buf[a..b])))
    }

    /// The next line that is not blank, or `None` at the end.
    pub fn next_nonblank(&mut self) -> Result<Option<(u64, &[u8])>, FileError> {
        while let Some((a, b)) = self.next_span()? {
            if !self.buf[a..b].iter().all(u8::is_ascii_whitespace) {
                return Ok(Some((self.line, &self.buf[a..b])));
            }
        }
        Ok(None)
    }

    /// Up to `max` further lines, copied into `block` (so they can be
    /// parsed on several cores while this reader moves on).
    pub fn next_lines(&mut self, max: usize, block: &mut LineBlock) -> Result<(), FileError> {
        block.text.clear();
        block.spans.clear();
        block.first_line = self.line + 1;
        while block.spans.len() < max {
            let Some((a, b)) = self.next_span()? else {
                break;
            };
            let start = block.text.len();
            block.text.extend_from_slice(&self.buf[a..b]);
            block.spans.push((start, block.text.len()));
        }
        Ok(())
    }

    fn next_span(&mut self) -> Result<Option<(usize, usize)>, FileError> {
        let (start, mut stop) = loop {
            if let Some(i) = memchr::memchr(b'\n', &self.buf[self.pos..self.end]) {
                let start = self.pos;
                self.pos += i + 1;
                break (start, start + i);
            }
            if self.end - self.pos > MAX_LINE {
                return Err(self.origin.at_line(
                    self.line + 1,
                    format!("line longer than {MAX_LINE} bytes: not a text point file?"),
                ));
            }
            if self.eof {
                if self.pos == self.end {
                    return Ok(None);
                }
                let start = self.pos;
                self.pos = self.end;
                break (start, self.end);
            }
            self.fill()?;
        };
        self.line += 1;
        self.consumed += (self.pos - start) as u64;
        if stop > start && self.buf[stop - 1] == b'\r' {
            stop -= 1;
        }
        Ok(Some((start, stop)))
    }

    /// Hands the unread rest of the buffer and the stream to a binary
    /// reader (PLY and PCD have a text header and a binary body).
    pub fn into_rest(self) -> (Vec<u8>, R, u64) {
        (
            self.buf[self.pos..self.end].to_vec(),
            self.inner,
            self.consumed,
        )
    }

    fn fill(&mut self) -> Result<(), FileError> {
        if self.pos > 0 {
            self.buf.copy_within(self.pos..self.end, 0);
            self.end -= self.pos;
            self.pos = 0;
        }
        if self.end == self.buf.len() {
            self.buf.resize(self.buf.len() * 2, 0);
        }
        loop {
            match self.inner.read(&mut self.buf[self.end..]) {
                Ok(0) => {
                    self.eof = true;
                    return Ok(());
                }
                Ok(n) => {
                    self.end += n;
                    return Ok(());
                }
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(self.origin.io(e)),
            }
        }
    }
}

/// Consecutive lines of a file, held apart from its reader.
#[derive(Default)]
pub struct LineBlock {
    text: Vec<u8>,
    spans: Vec<(usize, usize)>,
    /// Number of the first line (1-based).
    pub first_line: u64,
}

impl LineBlock {
    pub fn len(&self) -> usize {
        self.spans.len()
    }

    pub fn is_empty(&self) -> bool {
        self.spans.is_empty()
    }

    pub fn line(&self, k: usize) -> &[u8] {
        let (a, b) = self.spans[k];
        &self.text[a..b]
    }
}

fn is_separator(b: u8) -> bool {
    b == b' ' || b == b'\t' || b == b','
}

/// Splits on spaces, tabs and commas into `out`; returns the field count
/// (which may exceed `out.len()`: extra fields are counted, not kept).
pub fn split_fields<'a>(line: &'a [u8], out: &mut [&'a [u8]; MAX_FIELDS]) -> usize {
    let mut n = 0;
    let mut i = 0;
    let len = line.len();
    while i < len {
        while i < len && is_separator(line[i]) {
            i += 1;
        }
        if i == len {
            break;
        }
        let start = i;
        while i < len && !is_separator(line[i]) {
            i += 1;
        }
        if n < MAX_FIELDS {
            out[n] = &line[start..i];
        }
        n += 1;
    }
    n
}

/// Parses a decimal number; the error text says what the field held.
pub fn parse_f64(field: &[u8]) -> Result<f64, String> {
    match fast_float2::parse::<f64, _>(field) {
        Ok(v) => Ok(v),
        Err(_) => Err(format!(
            "expected a number, found {:?}",
            String::from_utf8_lossy(&field[..field.len().min(40)])
        )),
    }
}

pub fn parse_u64(field: &[u8]) -> Result<u64, String> {
    std::str::from_utf8(field)
        .ok()
        .and_then(|s| s.parse().ok())
        .ok_or_else(|| {
            format!(
                "expected a whole number, found {:?}",
                String::from_utf8_lossy(&field[..field.len().min(40)])
            )
        })
}

/// Parses a colour channel 0..255 (written as integer or float).
pub fn parse_channel(field: &[u8]) -> Result<u8, String> {
    let v = parse_f64(field)?;
    if (0.0..=255.0).contains(&v) {
        Ok(v.round() as u8)
    } else {
        Err(format!("colour channel {v} outside 0..255"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_handle_crlf_missing_final_newline_and_tiny_reads() {
        struct OneByte<'a>(&'a [u8]);
        impl Read for OneByte<'_> {
            fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
                if self.0.is_empty() || buf.is_empty() {
                    return Ok(0);
                }
                buf[0] = self.0[0];
                self.0 = &self.0[1..];
                Ok(1)
            }
        }
        let mut lines = Lines::new(OneByte(b"a b\r\n\n  \nc"), Origin::new("t"));
        assert_eq!(lines.next_line().unwrap(), Some((1, &b"a b"[..])));
        assert_eq!(lines.next_nonblank().unwrap(), Some((4, &b"c"[..])));
        assert_eq!(lines.next_line().unwrap(), None);
        assert_eq!(lines.bytes_consumed(), 10);
    }

    #[test]
    fn a_block_of_lines_knows_where_it_starts() {
        let mut lines = Lines::new(&b"h\n1 2\r\n3 4\n5 6"[..], Origin::new("t"));
        lines.next_line().unwrap();
        let mut block = LineBlock::default();
        lines.next_lines(2, &mut block).unwrap();
        assert_eq!((block.first_line, block.len()), (2, 2));
        assert_eq!((block.line(0), block.line(1)), (&b"1 2"[..], &b"3 4"[..]));
        lines.next_lines(5, &mut block).unwrap();
        assert_eq!(
            (block.first_line, block.len(), block.line(0)),
            (4, 1, &b"5 6"[..])
        );
        lines.next_lines(5, &mut block).unwrap();
        assert!(block.is_empty());
    }

    #[test]
    fn fields_split_on_mixed_separators() {
        let mut f = [&b""[..]; MAX_FIELDS];
        let n = split_fields(b"  1.5,2\t-3 , 4 ", &mut f);
        assert_eq!(n, 4);
        assert_eq!(&f[..4], &[&b"1.5"[..], b"2", b"-3", b"4"]);
    }

    #[test]
    fn numbers_parse_or_say_what_was_found() {
        assert_eq!(parse_f64(b"-1.25e3"), Ok(-1250.0));
        assert!(parse_f64(b"nan").unwrap().is_nan());
        assert!(parse_f64(b"1.2.3").unwrap_err().contains("\"1.2.3\""));
        assert!(parse_u64(b"12x").is_err());
    }
}
