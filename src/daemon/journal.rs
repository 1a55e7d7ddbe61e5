//! The scan journal (protocol/journal.md): every point the store keeps is
//! appended here, with its setup, before STATUS calls it stored, so a
//! daemon killed mid-scan resumes with nothing lost. Records are framed
//! with a length and a CRC-32C; a torn tail (the record being written when
//! the process died) is found, reported and cut off, never fatal.

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use nalgebra::{Matrix3, Vector3};

use crate::cloud::{Batch, Point, Pose, Setup};

pub const FILE_NAME: &str = "journal.fnj";
const MAGIC: &[u8; 8] = b"FENJRNL1";
const SETUP: u8 = 1;
const POINTS: u8 = 2;
/// No record is larger: a corrupt length can never cause a huge read.
const MAX_RECORD: usize = 64 << 20;
/// x, y, z as f64 and intensity as f32 (NaN: none).
const POINT_BYTES: usize = 28;

#[derive(Debug, thiserror::Error)]
pub enum JournalError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: not a Fenestra journal (bad magic)")]
    NotAJournal { path: PathBuf },
    #[error("{path}: byte {offset}: {message}")]
    Corrupt {
        path: PathBuf,
        offset: u64,
        message: String,
    },
}

/// What a journal held when opened.
#[derive(Debug, Default)]
pub struct Recovered {
    pub batches: Vec<Batch>,
    pub points: u64,
    /// A torn or damaged tail cut off: its offset and length in bytes.
    pub truncated: Option<(u64, u64)>,
}

pub struct Journal {
    path: PathBuf,
    file: BufWriter<File>,
    written_setups: rustc_hash::FxHashSet<u32>,
    /// Points handed to the operating system so far (see `flush`).
    flushed: Arc<AtomicU64>,
    stop: Arc<AtomicBool>,
}

impl Drop for Journal {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

impl Journal {
    /// Opens (or creates) the journal in `dir`, reading back what it holds.
    pub fn open(dir: &Path) -> Result<(Journal, Recovered), JournalError> {
        let path = dir.join(FILE_NAME);
        let io = |source| JournalError::Io {
            path: path.clone(),
            source,
        };
        std::fs::create_dir_all(dir).map_err(io)?;
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(io)?;
        let mut bytes = Vec::new();
        file.read_to_end(&mut bytes).map_err(io)?;
        let recovered = if bytes.is_empty() {
            file.write_all(MAGIC).map_err(io)?;
            Recovered::default()
        } else {
            let r = read(&path, &bytes)?;
            if let Some((offset, len)) = r.truncated {
                tracing::warn!(
                    "{}: damaged tail of {len} bytes at byte {offset} cut off",
                    path.display()
                );
                file.set_len(offset).map_err(io)?;
            }
            r
        };
        file.seek(SeekFrom::End(0)).map_err(io)?;
        let written_setups = recovered.batches.iter().map(|b| b.setup.id).collect();
        let journal = Journal {
            path,
            file: BufWriter::with_capacity(1 << 20, file),
            written_setups,
            flushed: Arc::new(AtomicU64::new(recovered.points)),
            stop: Arc::new(AtomicBool::new(false)),
        };
        Ok((journal, recovered))
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends points (buffered; see [`Journal::flush`]).
    pub fn append(&mut self, setup: &Setup, points: &[Point]) -> std::io::Result<()> {
        if self.written_setups.insert(setup.id) {
            let payload = encode_setup(setup);
            self.record(SETUP, &payload)?;
        }
        // Bounded records, so a reader never holds more than MAX_RECORD.
        for chunk in points.chunks((MAX_RECORD - 8) / POINT_BYTES) {
            let mut payload = Vec::with_capacity(8 + chunk.len() * POINT_BYTES);
            payload.extend_from_slice(&setup.id.to_le_bytes());
            payload.extend_from_slice(&(chunk.len() as u32).to_le_bytes());
            for p in chunk {
                for v in [p.x, p.y, p.z] {
                    payload.extend_from_slice(&v.to_le_bytes());
                }
                payload.extend_from_slice(&p.intensity.unwrap_or(f32::NAN).to_le_bytes());
            }
            self.record(POINTS, &payload)?;
        }
        Ok(())
    }

    fn record(&mut self, kind: u8, payload: &[u8]) -> std::io::Result<()> {
        let len = (payload.len() + 1) as u32;
        let crc = crc32c::crc32c_append(crc32c::crc32c(&[kind]), payload);
        self.file.write_all(&len.to_le_bytes())?;
        self.file.write_all(&[kind])?;
        self.file.write_all(payload)?;
        self.file.write_all(&crc.to_le_bytes())
    }

    /// Hands what is buffered to the operating system: it survives the
    /// process being killed. `points` is how many points the journal then
    /// holds, for the syncer.
    pub fn flush(&mut self, points: u64) -> std::io::Result<()> {
        self.file.flush()?;
        self.flushed.store(points, Ordering::Release);
        Ok(())
    }

    /// Flushes and waits for the disk: it survives a power cut.
    pub fn sync(&mut self) -> std::io::Result<()> {
        self.file.flush()?;
        self.file.get_ref().sync_data()
    }

    /// A thread that puts what was flushed on the disk every `every`
    /// (fdatasync can take long: never on the fitting thread) and then
    /// tells `durable` how many points are safe.
    pub fn spawn_syncer(
        &self,
        every: std::time::Duration,
        durable: impl Fn(u64) + Send + 'static,
    ) -> std::io::Result<()> {
        let file = self.file.get_ref().try_clone()?;
        let (flushed, stop, path) = (self.flushed.clone(), self.stop.clone(), self.path.clone());
        std::thread::Builder::new()
            .name("journal sync".into())
            .spawn(move || {
                let mut done = u64::MAX;
                loop {
                    let stopping = stop.load(Ordering::Relaxed);
                    let n = flushed.load(Ordering::Acquire);
                    if n != done {
                        match file.sync_data() {
                            Ok(()) => {
                                durable(n);
                                done = n;
                            }
                            Err(e) => tracing::error!("journal {}: {e}", path.display()),
                        }
                    }
                    if stopping {
                        return;
                    }
                    std::thread::sleep(every);
                }
            })?;
        Ok(())
    }
}

/// Reads a whole journal without modifying it (for `fenestra export`).
pub fn read_dir(dir: &Path) -> Result<Recovered, JournalError> {
    let path = dir.join(FILE_NAME);
    let bytes = std::fs::read(&path).map_err(|source| JournalError::Io {
        path: path.clone(),
        source,
    })?;
    read(&path, &bytes)
}

fn read(path: &Path, bytes: &[u8]) -> Result<Recovered, JournalError> {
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
            // A torn or damaged record: everything from here is the tail.
            out.truncated = Some((at as u64, (bytes.len() - at) as u64));
            break;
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
                let setup = setups
                    .get(&setup)
                    .ok_or_else(|| corrupt(at, format!("points of setup {setup} before it")))?
                    .clone();
                out.points += points.len() as u64;
                out.batches.push(Batch { setup, points });
            }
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
    (crc32c::crc32c(record) == crc).then_some(record)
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

#[cfg(test)]
mod tests {
    use super::*;

    fn setup(id: u32) -> Setup {
        Setup {
            id,
            name: Some(format!("station {id}")),
            pose: Pose::from_heading(0.3, [10.0, 20.0, 1.5]),
        }
    }

    fn points(n: usize) -> Vec<Point> {
        (0..n)
            .map(|i| Point {
                intensity: (i % 2 == 0).then_some(i as f32),
                ..Point::new(i as f64, 0.5, -1.25)
            })
            .collect()
    }

    #[test]
    fn what_is_appended_comes_back_with_its_setups() {
        let dir = tempfile::tempdir().unwrap();
        let (mut j, r) = Journal::open(dir.path()).unwrap();
        assert_eq!(r.points, 0);
        j.append(&setup(0), &points(3)).unwrap();
        j.append(&setup(7), &points(2)).unwrap();
        j.append(&setup(0), &points(1)).unwrap();
        j.flush(0).unwrap();
        drop(j);
        let (_, r) = Journal::open(dir.path()).unwrap();
        assert_eq!(r.points, 6);
        assert_eq!(r.truncated, None);
        assert_eq!(r.batches.len(), 3);
        assert_eq!(*r.batches[1].setup, setup(7));
        assert_eq!(r.batches[0].points, points(3));
    }

    #[test]
    fn a_torn_tail_is_reported_cut_and_the_rest_kept() {
        let dir = tempfile::tempdir().unwrap();
        let (mut j, _) = Journal::open(dir.path()).unwrap();
        j.append(&setup(0), &points(10)).unwrap();
        j.flush(0).unwrap();
        let good = std::fs::metadata(j.path()).unwrap().len();
        j.append(&setup(0), &points(10)).unwrap();
        j.flush(0).unwrap();
        let path = j.path().to_path_buf();
        drop(j);
        let full = std::fs::metadata(&path).unwrap().len();
        // The process died halfway through writing the second record.
        let file = OpenOptions::new().write(true).open(&path).unwrap();
        file.set_len(full - 50).unwrap();
        let (mut j, r) = Journal::open(dir.path()).unwrap();
        assert_eq!(r.points, 10);
        assert_eq!(r.truncated, Some((good, full - 50 - good)));
        assert_eq!(std::fs::metadata(&path).unwrap().len(), good);
        // And appending goes on from the good end.
        j.append(&setup(0), &points(1)).unwrap();
        j.flush(0).unwrap();
        drop(j);
        assert_eq!(read_dir(dir.path()).unwrap().points, 11);
    }

    #[test]
    fn a_flipped_bit_ends_the_journal_there() {
        let dir = tempfile::tempdir().unwrap();
        let (mut j, _) = Journal::open(dir.path()).unwrap();
        j.append(&setup(0), &points(4)).unwrap();
        j.append(&setup(0), &points(4)).unwrap();
        j.flush(0).unwrap();
        let path = j.path().to_path_buf();
        drop(j);
        let mut bytes = std::fs::read(&path).unwrap();
        let n = bytes.len();
        bytes[n - 10] ^= 0x10;
        std::fs::write(&path, &bytes).unwrap();
        let r = read_dir(dir.path()).unwrap();
        assert_eq!(r.points, 4);
        assert!(r.truncated.is_some());
    }

    #[test]
    fn other_files_are_refused_by_name() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join(FILE_NAME), b"ply\nformat ascii").unwrap();
        let e = read_dir(dir.path()).unwrap_err();
        assert!(e.to_string().contains("not a Fenestra journal"), "{e}");
    }
}
