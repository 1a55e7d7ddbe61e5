//! The journal's bytes (protocol/journal.md): records framed with a
//! length and a CRC-32C, encoded and decoded, and a whole file read back
//! record by record, resynchronising past damage.

use std::path::Path;
use std::sync::Arc;

use nalgebra::{Matrix3, Vector3};

use super::{JournalError, Recovered};
use crate::cloud::{Batch, Point, Pose, Setup};

pub const MAGIC: &[u8; 8] = b"FENJRNL1";
const SETUP: u8 = 1;
const POINTS: u8 = 2;
const FILE: u8 = 3;
/// No record is larger: a corrupt length can never cause a huge read.
const MAX_RECORD: usize = 64 << 20;
/// x, y, z as f64 and intensity as f32 (NaN: none).
const POINT_BYTES: usize = 28;

/// Appends one framed record to `out`.
fn record(out: &mut Vec<u8>, kind: u8, payload: &[u8]) {
    let len = (payload.len() + 1) as u32;
    let mut crc = crc32c::crc32c(&[kind]);
    crc = crc32c::crc32c_append(crc, payload);
    out.extend_from_slice(&len.to_le_bytes());
    out.push(kind);
    out.extend_from_slice(payload);
    out.extend_from_slice(&crc.to_le_bytes());
}

/// A setup record.
pub fn setup_record(out: &mut Vec<u8>, setup: &Setup) {
    record(out, SETUP, &encode_setup(setup));
}

/// A file-taken record (the folder source).
pub fn file_record(out: &mut Vec<u8>, file: &crate::daemon::folder::TakenFile) {
    record(out, FILE, &file.encode());
}

/// Points records of `setup`, each small enough for a reader to hold.
pub fn points_records(out: &mut Vec<u8>, setup: u32, points: &[Point]) {
    for chunk in points.chunks((MAX_RECORD - 8) / POINT_BYTES) {
        let mut payload = Vec::with_capacity(8 + chunk.len() * POINT_BYTES);
        payload.extend_from_slice(&setup.to_le_bytes());
        payload.extend_from_slice(&(chunk.len() as u32).to_le_bytes());
        for p in chunk {
            for v in [p.x, p.y, p.z] {
                payload.extend_from_slice(&v.to_le_bytes());
            }
            payload.extend_from_slice(&p.intensity.unwrap_or(f32::NAN).to_le_bytes());
        }
        record(out, POINTS, &payload);
    }
}

/// Everything `bytes` (a whole journal file at `path`) holds. Damage in
/// the middle is stepped over: reading resumes at the next offset where a
/// whole record with a good CRC and a known kind begins, and the span is
/// listed in `damaged`. Damage with no good record after it is the torn
/// tail.
pub fn read(path: &Path, bytes: &[u8]) -> Result<Recovered, JournalError> {
    if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
        return Err(JournalError::NotAJournal {
            path: path.to_path_buf(),
        });
    }
    let mut out = Recovered::default();
    let mut setups: rustc_hash::FxHashMap<u32, Arc<Setup>> = Default::default();
    let mut at = MAGIC.len();
    let corrupt = |offset: usize, message: String| JournalError::Corrupt {
        path: path.to_path_buf(),
        offset: offset as u64,
        message,
    };
    while at < bytes.len() {
        let Some(record) = frame(&bytes[at..]) else {
            match (at + 1..bytes.len()).find(|&k| frame(&bytes[k..]).is_some()) {
                Some(next) => {
                    out.damaged.push((at as u64, (next - at) as u64));
                    at = next;
                    continue;
                }
                None => {
                    out.truncated = Some((at as u64, (bytes.len() - at) as u64));
                    break;
                }
            }
        };
        let (kind, payload) = (record[0], &record[1..]);
        match kind {
            SETUP => {
                let setup = decode_setup(payload)
                    .ok_or_else(|| corrupt(at, "malformed setup record".into()))?;
                setups.insert(setup.id, Arc::new(setup));
            }
            POINTS => {
                let (setup, points) = decode_points(payload)
                    .ok_or_else(|| corrupt(at, "malformed points record".into()))?;
                match setups.get(&setup) {
                    Some(setup) => {
                        out.points += points.len() as u64;
                        out.batches.push(Batch {
                            setup: setup.clone(),
                            points,
                        });
                    }
                    // Its setup record was in a damaged span: without the
                    // scanner's pose the points cannot be placed honestly.
                    None if !out.damaged.is_empty() => out.lost_points += points.len() as u64,
                    None => return Err(corrupt(at, format!("points of setup {setup} before it"))),
                }
            }
            FILE => out.files.push(
                crate::daemon::folder::TakenFile::decode(payload)
                    .ok_or_else(|| corrupt(at, "malformed file record".into()))?,
            ),
            k => return Err(corrupt(at, format!("unknown record kind {k}"))),
        }
        at += 4 + record.len() + 4;
    }
    Ok(out)
}

/// The record (kind and payload) at the start of `bytes`, if whole and
/// its CRC holds.
fn frame(bytes: &[u8]) -> Option<&[u8]> {
    let len = u32::from_le_bytes(bytes.get(..4)?.try_into().ok()?) as usize;
    if len == 0 || len > MAX_RECORD {
        return None;
    }
    let record = bytes.get(4..4 + len)?;
    let crc = u32::from_le_bytes(bytes.get(4 + len..8 + len)?.try_into().ok()?);
    let known = matches!(record.first(), Some(&SETUP | &POINTS | &FILE));
    (known && crc32c::crc32c(record) == crc).then_some(record)
}

fn encode_setup(setup: &Setup) -> Vec<u8> {
    let mut out = Vec::with_capacity(4 + 96 + 2);
    out.extend_from_slice(&setup.id.to_le_bytes());
    let r = setup.pose.rotation;
    for i in 0..3 {
        for j in 0..3 {
            out.extend_from_slice(&r[(i, j)].to_le_bytes());
        }
    }
    for v in setup.pose.translation.iter() {
        out.extend_from_slice(&v.to_le_bytes());
    }
    let name = setup.name.as_deref().unwrap_or("").as_bytes();
    let name = &name[..name.len().min(u16::MAX as usize)];
    out.extend_from_slice(&(name.len() as u16).to_le_bytes());
    out.extend_from_slice(name);
    out
}

fn f64_at(b: &[u8], i: usize) -> Option<f64> {
    Some(f64::from_le_bytes(b.get(i..i + 8)?.try_into().ok()?))
}

fn u32_at(b: &[u8], i: usize) -> Option<u32> {
    Some(u32::from_le_bytes(b.get(i..i + 4)?.try_into().ok()?))
}

fn decode_setup(b: &[u8]) -> Option<Setup> {
    let id = u32_at(b, 0)?;
    let v: Vec<f64> = (0..12)
        .map(|k| f64_at(b, 4 + 8 * k))
        .collect::<Option<_>>()?;
    let rotation = Matrix3::from_row_slice(&v[..9]);
    let translation = Vector3::new(v[9], v[10], v[11]);
    let pose = Pose::new(rotation, translation).ok()?;
    let n = u16::from_le_bytes(b.get(100..102)?.try_into().ok()?) as usize;
    let name = std::str::from_utf8(b.get(102..102 + n)?).ok()?;
    Some(Setup {
        id,
        name: (!name.is_empty()).then(|| name.to_string()),
        pose,
        scale: None,
    })
}

fn decode_points(b: &[u8]) -> Option<(u32, Vec<Point>)> {
    let setup = u32_at(b, 0)?;
    let n = u32_at(b, 4)? as usize;
    if b.len() != 8 + n * POINT_BYTES {
        return None;
    }
    let points = b[8..]
        .chunks_exact(POINT_BYTES)
        .map(|c| {
            let f = |i| f64::from_le_bytes(c[i..i + 8].try_into().unwrap_or([0; 8]));
            let intensity = f32::from_le_bytes(c[24..28].try_into().unwrap_or([0; 4]));
            Point {
                x: f(0),
                y: f(8),
                z: f(16),
                intensity: (!intensity.is_nan()).then_some(intensity),
                rgb: None,
            }
        })
        .collect();
    Some((setup, points))
}
