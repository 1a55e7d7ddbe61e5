//! The receiving side of the byte stream: GeoCOM lines and point frames
//! out of one buffer, as a `tokio_util` decoder. Garbage never ends the
//! stream: the decoder skips a byte at a time to the next valid frame or
//! line and counts what it skipped.

use bytes::{Buf, BytesMut};

use super::frame::{self, Frame, Reject};
use super::geocom::{Line, MAX_LINE};

#[derive(Debug, Clone, PartialEq)]
pub enum Message {
    Line(Line),
    Frame(Frame),
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DecoderStats {
    /// Bytes consumed in all (offset of the next byte in the stream).
    pub bytes: u64,
    pub frames: u64,
    pub lines: u64,
    /// Bytes that belonged to no valid frame or line.
    pub skipped: u64,
    /// Frame candidates whose CRC-32C did not match.
    pub crc_errors: u64,
    /// Line candidates that did not parse.
    pub bad_lines: u64,
}

#[derive(Debug, Default)]
pub struct Decoder {
    stats: DecoderStats,
}

fn printable(b: u8) -> bool {
    (0x20..0x7f).contains(&b)
}

impl Decoder {
    pub fn new() -> Decoder {
        Decoder::default()
    }

    pub fn stats(&self) -> DecoderStats {
        self.stats
    }

    fn advance(&mut self, src: &mut BytesMut, n: usize) {
        src.advance(n);
        self.stats.bytes += n as u64;
    }

    fn skip(&mut self, src: &mut BytesMut) {
        self.advance(src, 1);
        self.stats.skipped += 1;
    }

    /// The next message, or `None` when more bytes are needed.
    pub fn next(&mut self, src: &mut BytesMut) -> Option<Message> {
        loop {
            let &first = src.first()?;
            match first {
                b'\r' | b'\n' => self.advance(src, 1),
                0xFE => {
                    if src.len() < 2 {
                        return None;
                    }
                    if src[1] != frame::SYNC[1] {
                        self.skip(src);
                        continue;
                    }
                    match Frame::decode(src) {
                        Ok((f, len)) => {
                            self.advance(src, len);
                            self.stats.frames += 1;
                            return Some(Message::Frame(f));
                        }
                        Err(Reject::Incomplete) => return None,
                        Err(Reject::BadChecksum) => {
                            self.stats.crc_errors += 1;
                            self.skip(src);
                        }
                        Err(Reject::BadHeader) => self.skip(src),
                    }
                }
                b'%' | b'?' | b'c' => {
                    let window = &src[..src.len().min(MAX_LINE + 2)];
                    let end = window
                        .iter()
                        .position(|&b| b == b'\n' || !(printable(b) || b == b'\r'));
                    match end {
                        Some(i) if window[i] == b'\n' => {
                            let mut text = &window[..i];
                            if let [rest @ .., b'\r'] = text {
                                text = rest;
                            }
                            // Printable ASCII throughout, so valid UTF-8.
                            let parsed = std::str::from_utf8(text).ok().map(Line::parse);
                            match parsed {
                                Some(Ok(line)) if !text.contains(&b'\r') => {
                                    self.advance(src, i + 1);
                                    self.stats.lines += 1;
                                    return Some(Message::Line(line));
                                }
                                _ => {
                                    self.stats.bad_lines += 1;
                                    self.skip(src);
                                }
                            }
                        }
                        // A byte no line holds: not a line.
                        Some(_) => self.skip(src),
                        None if window.len() > MAX_LINE => {
                            self.stats.bad_lines += 1;
                            self.skip(src);
                        }
                        None => return None,
                    }
                }
                _ => self.skip(src),
            }
        }
    }
}

impl tokio_util::codec::Decoder for Decoder {
    type Item = Message;
    type Error = std::io::Error;

    fn decode(&mut self, src: &mut BytesMut) -> Result<Option<Message>, std::io::Error> {
        Ok(self.next(src))
    }

    fn decode_eof(&mut self, src: &mut BytesMut) -> Result<Option<Message>, std::io::Error> {
        let msg = self.next(src);
        if msg.is_none() && !src.is_empty() {
            // A cut-off frame or line at the end: counted, not an error.
            let n = src.len();
            self.advance(src, n);
            self.stats.skipped += n as u64;
        }
        Ok(msg)
    }
}

#[cfg(test)]
mod tests {
    use super::super::frame::FramePoint;
    use super::*;
    use proptest::prelude::*;

    fn frame(seq: u32, n: usize) -> Frame {
        Frame {
            setup: 3,
            seq,
            timestamp_us: 1_000_000 + u64::from(seq),
            points: (0..n)
                .map(|i| {
                    let f = i as f64;
                    FramePoint {
                        hz: 0.01 * f,
                        v: 1.0 + 0.001 * f,
                        distance: if i % 7 == 3 {
                            None
                        } else {
                            Some(5.0 + 0.01 * f)
                        },
                        intensity: (i % 100) as f32 / 100.0,
                    }
                    .quantised()
                })
                .collect(),
        }
    }

    fn messages() -> Vec<Message> {
        vec![
            Message::Line(Line::Reply {
                rc_com: 0,
                trid: 1,
                crc: None,
                rc: 0,
                values: vec!["12".into()],
            }),
            Message::Frame(frame(0, 50)),
            Message::Frame(frame(1, 1)),
            Message::Line(Line::Reply {
                rc_com: 0,
                trid: 2,
                crc: Some(true),
                rc: 0,
                values: vec!["\"TS30\"".into()],
            }),
            Message::Frame(frame(2, 4096)),
            Message::Line(Line::AbortAnswer),
        ]
    }

    fn encode(m: &Message, out: &mut Vec<u8>) {
        match m {
            Message::Frame(f) => f.encode(out),
            Message::Line(l) => {
                let crc = matches!(l, Line::Reply { crc: Some(_), .. });
                out.extend_from_slice(l.encode(crc).as_bytes());
            }
        }
    }

    fn decode_all(bytes: &[u8], cuts: &[usize]) -> (Vec<Message>, DecoderStats) {
        let mut d = Decoder::new();
        let mut buf = BytesMut::new();
        let mut out = Vec::new();
        let mut at = 0;
        let mut cuts: Vec<usize> = cuts.iter().map(|c| c % (bytes.len() + 1)).collect();
        cuts.sort_unstable();
        cuts.push(bytes.len());
        for c in cuts {
            buf.extend_from_slice(&bytes[at..c.max(at)]);
            at = c.max(at);
            while let Some(m) = d.next(&mut buf) {
                out.push(m);
            }
        }
        (out, d.stats())
    }

    #[test]
    fn a_corrupt_frame_is_counted_and_the_next_one_decoded() {
        let mut bytes = Vec::new();
        frame(0, 10).encode(&mut bytes);
        let second = bytes.len();
        frame(1, 10).encode(&mut bytes);
        bytes[40] ^= 0x10;
        let (out, stats) = decode_all(&bytes, &[]);
        assert_eq!(out, vec![Message::Frame(frame(1, 10))]);
        assert_eq!(stats.crc_errors, 1);
        // Every byte of the corrupt frame is skipped but for CR and LF,
        // which separate lines wherever they are.
        let separators = bytes[..second]
            .iter()
            .filter(|b| matches!(b, b'\r' | b'\n'))
            .count();
        assert_eq!(stats.skipped, (second - separators) as u64);
        assert_eq!(stats.bytes, bytes.len() as u64);
    }

    proptest! {
        #[test]
        fn any_bytes_decode_without_panic(bytes in proptest::collection::vec(any::<u8>(), 0..3000)) {
            let (_, stats) = decode_all(&bytes, &[bytes.len() / 3]);
            prop_assert!(stats.bytes <= bytes.len() as u64);
        }

        #[test]
        fn a_valid_stream_cut_anywhere_decodes_the_same(cuts in proptest::collection::vec(any::<usize>(), 0..8)) {
            let msgs = messages();
            let mut bytes = Vec::new();
            for m in &msgs {
                encode(m, &mut bytes);
            }
            let (out, stats) = decode_all(&bytes, &cuts);
            prop_assert_eq!(out, msgs);
            prop_assert_eq!(stats.skipped, 0);
        }

        #[test]
        fn garbage_between_messages_is_skipped_and_counted(
            garbage in proptest::collection::vec(proptest::collection::vec(0u8..=255, 0..40), 6),
        ) {
            let msgs = messages();
            let mut bytes = Vec::new();
            let mut junk = 0u64;
            for (m, g) in msgs.iter().zip(&garbage) {
                // Garbage that can begin no frame or line, ending in a newline.
                let g: Vec<u8> = g.iter().copied().filter(|b| !matches!(b, 0xFE | b'%' | b'?' | b'c' | b'\r' | b'\n')).collect();
                junk += g.len() as u64;
                bytes.extend_from_slice(&g);
                bytes.push(b'\n');
                encode(m, &mut bytes);
            }
            let (out, stats) = decode_all(&bytes, &[17, 5000]);
            prop_assert_eq!(out, msgs);
            prop_assert_eq!(stats.skipped, junk);
        }
    }
}
