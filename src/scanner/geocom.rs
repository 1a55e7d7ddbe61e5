//! GeoCOM ASCII lines: requests `%R1Q,...`, replies `%R1P,...`, the abort
//! `c` and its answer `?`, with the optional CRC-16/ARC field.

use std::fmt::Write;

/// The longest line accepted.
pub const MAX_LINE: usize = 1024;

const CRC16: crc::Crc<u16> = crc::Crc::<u16>::new(&crc::CRC_16_ARC);

pub fn crc16(bytes: &[u8]) -> u16 {
    CRC16.checksum(bytes)
}

#[derive(Debug, Clone, PartialEq)]
pub enum Line {
    Request {
        rpc: u32,
        trid: Option<u16>,
        /// `Some(valid)` when the request carried a CRC.
        crc: Option<bool>,
        params: Vec<String>,
    },
    Reply {
        rc_com: u32,
        trid: u16,
        crc: Option<bool>,
        rc: u32,
        values: Vec<String>,
    },
    /// `c`: abort the running procedure.
    Abort,
    /// `?`: the answer to an abort.
    AbortAnswer,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LineError {
    #[error("not a GeoCOM line: {0}")]
    Malformed(String),
}

fn malformed(text: &str) -> LineError {
    LineError::Malformed(text.chars().take(60).collect())
}

/// Splits on commas outside double quotes.
fn split_values(s: &str) -> Vec<String> {
    if s.is_empty() {
        return Vec::new();
    }
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut quoted = false;
    for ch in s.chars() {
        match ch {
            '"' => {
                quoted = !quoted;
                cur.push(ch);
            }
            ',' if !quoted => out.push(std::mem::take(&mut cur)),
            _ => cur.push(ch),
        }
    }
    out.push(cur);
    out
}

impl Line {
    /// Parses one line without its CR LF.
    pub fn parse(text: &str) -> Result<Line, LineError> {
        match text {
            "c" => return Ok(Line::Abort),
            "?" => return Ok(Line::AbortAnswer),
            _ => {}
        }
        let (head, body) = text.split_once(':').ok_or_else(|| malformed(text))?;
        let fields: Vec<&str> = head.split(',').collect();
        let num = |s: &str| s.trim().parse::<u32>().map_err(|_| malformed(text));
        // The CRC covers the line without its own field.
        let check = |crc_field: &str, without: String| -> Result<bool, LineError> {
            Ok(num(crc_field)? == u32::from(crc16(without.as_bytes())))
        };
        match fields.as_slice() {
            ["%R1Q", rpc, rest @ ..] if rest.len() <= 2 => {
                let trid = match rest.first() {
                    Some(t) => Some(u16::try_from(num(t)?).map_err(|_| malformed(text))?),
                    None => None,
                };
                let crc = match rest {
                    [t, c] => Some(check(c, format!("%R1Q,{rpc},{t}:{body}"))?),
                    _ => None,
                };
                Ok(Line::Request {
                    rpc: num(rpc)?,
                    trid,
                    crc,
                    params: split_values(body),
                })
            }
            ["%R1P", rc_com, trid, rest @ ..] if rest.len() <= 1 => {
                let crc = match rest {
                    [c] => Some(check(c, format!("%R1P,{rc_com},{trid}:{body}"))?),
                    _ => None,
                };
                let values = split_values(body);
                let (rc, values) = match values.split_first() {
                    Some((rc, v)) => (num(rc)?, v.to_vec()),
                    None => return Err(malformed(text)),
                };
                Ok(Line::Reply {
                    rc_com: num(rc_com)?,
                    trid: u16::try_from(num(trid)?).map_err(|_| malformed(text))?,
                    crc,
                    rc,
                    values,
                })
            }
            _ => Err(malformed(text)),
        }
    }

    /// The line with CR LF; `with_crc` adds the CRC field (requests and
    /// replies only).
    pub fn encode(&self, with_crc: bool) -> String {
        let (head, body) = match self {
            Line::Abort => return "c\r\n".into(),
            Line::AbortAnswer => return "?\r\n".into(),
            Line::Request {
                rpc, trid, params, ..
            } => {
                let t = trid.unwrap_or(0);
                let head = match (trid, with_crc) {
                    (None, false) => format!("%R1Q,{rpc}"),
                    _ => format!("%R1Q,{rpc},{t}"),
                };
                (head, params.join(","))
            }
            Line::Reply {
                rc_com,
                trid,
                rc,
                values,
                ..
            } => {
                let mut body = rc.to_string();
                for v in values {
                    body.push(',');
                    body.push_str(v);
                }
                (format!("%R1P,{rc_com},{trid}"), body)
            }
        };
        let mut out = head.clone();
        if with_crc {
            let crc = crc16(format!("{head}:{body}").as_bytes());
            let _ = write!(out, ",{crc}");
        }
        let _ = write!(out, ":{body}\r\n");
        out
    }
}

/// A double as GeoCOM writes it: fixed digits, trailing zeros dropped.
pub fn double(v: f64, digits: usize) -> String {
    let s = format!("{v:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// A string value: quoted, non-printable bytes as `\xHH`.
pub fn string(s: &str) -> String {
    let mut out = String::from("\"");
    for b in s.bytes() {
        if (0x20..0x7f).contains(&b) && b != b'"' && b != b'\\' {
            out.push(b as char);
        } else {
            let _ = write!(out, "\\x{b:02X}");
        }
    }
    out.push('"');
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc16_arc_matches_the_reference_values() {
        assert_eq!(crc16(b"123456789"), 0xBB3D);
        assert_eq!(crc16(b"%R1P,0,11:0"), 22896);
    }

    #[test]
    fn requests_and_replies_round_trip_with_and_without_crc() {
        let req = Line::Request {
            rpc: 2108,
            trid: Some(7),
            crc: None,
            params: vec!["100".into(), "1".into()],
        };
        for with_crc in [false, true] {
            let text = req.encode(with_crc);
            let parsed = Line::parse(text.trim_end()).unwrap();
            match parsed {
                Line::Request {
                    rpc,
                    trid,
                    crc,
                    params,
                } => {
                    assert_eq!((rpc, trid, params.len()), (2108, Some(7), 2));
                    assert_eq!(crc, with_crc.then_some(true));
                }
                other => panic!("{other:?}"),
            }
        }
        let reply = Line::Reply {
            rc_com: 0,
            trid: 11,
            crc: None,
            rc: 0,
            values: vec![],
        };
        assert_eq!(reply.encode(true), "%R1P,0,11,22896:0\r\n");
        let back = Line::parse("%R1P,0,11,22896:0").unwrap();
        assert!(matches!(
            back,
            Line::Reply {
                crc: Some(true),
                rc: 0,
                ..
            }
        ));
        assert!(matches!(
            Line::parse("%R1P,0,11,22897:0").unwrap(),
            Line::Reply {
                crc: Some(false),
                ..
            }
        ));
    }

    #[test]
    fn values_keep_quoted_commas_and_doubles_drop_trailing_zeros() {
        let r = Line::parse("%R1P,0,2:0,\"TS30, 0.5\",12").unwrap();
        assert!(matches!(r, Line::Reply { ref values, .. } if values == &["\"TS30, 0.5\"", "12"]));
        assert_eq!(double(1.5, 6), "1.5");
        assert_eq!(double(2.0, 6), "2");
        assert_eq!(string("a\"b"), "\"a\\x22b\"");
        assert!(Line::parse("%R1Q").is_err());
        assert!(Line::parse("hello").is_err());
    }
}
