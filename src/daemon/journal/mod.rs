//! The scan journal (protocol/journal.md): every point the store keeps is
//! appended here, with its setup, before STATUS calls it stored, so a
//! daemon killed mid-scan resumes with nothing lost. Records are framed
//! with a length and a CRC-32C (format.rs); a torn tail (the record being
//! written when the process died) is cut off, damage in the middle is
//! stepped over and kept aside, never fatal. The fitting thread only
//! encodes records; its own thread writes and syncs them (writer.rs), so
//! the disk never stalls ingest and no write fault loses a record.

mod format;
mod writer;

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::time::Duration;

use crossbeam_channel::Sender;

pub use format::read;
pub use writer::Event;
use writer::{Message, Writer};

use crate::cloud::{Batch, Point, Setup};

pub const FILE_NAME: &str = "journal.fnj";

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
    /// Damaged spans in the middle, stepped over: offset and length.
    pub damaged: Vec<(u64, u64)>,
    /// Points whose setup record was in a damaged span.
    pub lost_points: u64,
    /// Files the folder source took whole (their points are before them).
    pub files: Vec<crate::daemon::folder::TakenFile>,
}

pub struct Journal {
    path: PathBuf,
    /// Records encoded since the last flush.
    encoded: Vec<u8>,
    written_setups: rustc_hash::FxHashSet<u32>,
    to_writer: Sender<Message>,
    /// Until the writer thread is started.
    writer: Option<(Writer, crossbeam_channel::Receiver<Message>)>,
}

/// Makes a directory entry just created (a file, a rename) durable.
pub fn sync_dir(dir: &Path) -> std::io::Result<()> {
    File::open(dir)?.sync_all()
}

impl Journal {
    /// Opens (or creates) the journal in `dir`, reading back what it holds.
    /// Damage is set aside first: a torn tail is cut, damaged spans in
    /// the middle are moved to `journal.damaged.N` and the journal is
    /// rewritten without them.
    pub fn open(dir: &Path) -> Result<(Journal, Recovered), JournalError> {
        let path = dir.join(FILE_NAME);
        let io = |source| JournalError::Io {
            path: path.clone(),
            source,
        };
        let mut file = super::lock::open_in(dir, FILE_NAME).map_err(io)?;
        let mut bytes = Vec::new();
        file.read_to_end(&mut bytes).map_err(io)?;
        let recovered = if bytes.is_empty() {
            file.write_all(format::MAGIC).map_err(io)?;
            file.sync_all().map_err(io)?;
            sync_dir(dir).map_err(io)?;
            Recovered::default()
        } else {
            let r = read(&path, &bytes)?;
            if !r.damaged.is_empty() {
                file = set_aside(dir, &path, &bytes, &r).map_err(io)?;
            } else if let Some((offset, len)) = r.truncated {
                tracing::warn!(
                    "{}: damaged tail of {len} bytes at byte {offset} cut off",
                    path.display()
                );
                file.set_len(offset).map_err(io)?;
                file.sync_all().map_err(io)?;
            }
            r
        };
        let len = file.seek(SeekFrom::End(0)).map_err(io)?;
        let written_setups = recovered.batches.iter().map(|b| b.setup.id).collect();
        let (to_writer, messages) = crossbeam_channel::unbounded();
        let writer = Writer::new(path.clone(), file, len, recovered.points);
        let journal = Journal {
            path,
            encoded: Vec::new(),
            written_setups,
            to_writer,
            writer: Some((writer, messages)),
        };
        Ok((journal, recovered))
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Starts the thread that writes and syncs, every `every`, and tells
    /// `report` what became durable and what failed.
    pub fn start_writer(
        &mut self,
        every: Duration,
        report: impl Fn(Event) + Send + 'static,
    ) -> std::io::Result<()> {
        let Some((writer, messages)) = self.writer.take() else {
            return Ok(());
        };
        std::thread::Builder::new()
            .name("journal".into())
            .spawn(move || writer.run(messages, every, report))?;
        Ok(())
    }

    /// Appends points (encoded here; see [`Journal::flush`]).
    pub fn append(&mut self, setup: &Setup, points: &[Point]) {
        if self.written_setups.insert(setup.id) {
            format::setup_record(&mut self.encoded, setup);
        }
        format::points_records(&mut self.encoded, setup.id, points);
    }

    /// Records that a file was taken whole: after its points, so a file
    /// cut short by a crash is taken again on restart (its points then
    /// fall into voxels already held).
    pub fn append_file(&mut self, file: &crate::daemon::folder::TakenFile) {
        format::file_record(&mut self.encoded, file);
    }

    /// Hands what is encoded to the writer; `points` is how many points
    /// the journal then holds.
    pub fn flush(&mut self, points: u64) {
        let bytes = std::mem::take(&mut self.encoded);
        let _ = self.to_writer.send(Message::Records { bytes, points });
    }

    /// Flushes and waits (at most `limit`) until the writer has synced it.
    pub fn sync(&mut self, points: u64, limit: Duration) -> Result<(), String> {
        if self.writer.is_some() {
            // Never started (a test): nothing would answer.
            return Err("the journal writer is not running".into());
        }
        self.flush(points);
        let (reply, answer) = crossbeam_channel::bounded(1);
        let _ = self.to_writer.send(Message::Sync(reply));
        answer
            .recv_timeout(limit)
            .map_err(|_| format!("no sync within {limit:?}"))?
    }
}

/// Moves the damaged spans of the journal at `path` (whose content is
/// `bytes`) to `journal.damaged.N` and rewrites the journal without them
/// (and without a torn tail); returns the new file, open at its end.
fn set_aside(dir: &Path, path: &Path, bytes: &[u8], r: &Recovered) -> std::io::Result<File> {
    let n = (0..)
        .find(|n| !dir.join(format!("journal.damaged.{n}")).exists())
        .unwrap_or(0);
    let damaged_path = dir.join(format!("journal.damaged.{n}"));
    let mut damaged = File::create(&damaged_path)?;
    let mut good = Vec::with_capacity(bytes.len());
    let mut at = 0usize;
    let spans = r.damaged.iter().chain(r.truncated.iter());
    for &(offset, len) in spans {
        let (offset, len) = (offset as usize, len as usize);
        good.extend_from_slice(&bytes[at..offset]);
        damaged.write_all(&bytes[offset..offset + len])?;
        at = offset + len;
    }
    good.extend_from_slice(&bytes[at..]);
    damaged.sync_all()?;
    let moved: u64 = r.damaged.iter().map(|d| d.1).sum();
    tracing::warn!(
        "{}: {moved} damaged bytes at {:?} (offset, length) moved to {}; {} points after them kept{}",
        path.display(),
        r.damaged,
        damaged_path.display(),
        r.points,
        if r.lost_points > 0 {
            format!(", {} points of a damaged setup record lost", r.lost_points)
        } else {
            String::new()
        }
    );
    let tmp = dir.join(format!("{FILE_NAME}.tmp"));
    let mut file = File::create(&tmp)?;
    file.write_all(&good)?;
    file.sync_all()?;
    std::fs::rename(&tmp, path)?;
    sync_dir(dir)?;
    let mut file = OpenOptions::new().read(true).write(true).open(path)?;
    file.seek(SeekFrom::End(0))?;
    Ok(file)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloud::Pose;

    fn setup(id: u32) -> Setup {
        Setup {
            id,
            name: Some(format!("station {id}")),
            pose: Pose::from_heading(0.3, [10.0, 20.0, 1.5]),
            scale: None,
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

    /// A journal in `dir` with its writer running.
    fn opened(dir: &Path) -> (Journal, Recovered) {
        let (mut j, r) = Journal::open(dir).unwrap();
        j.start_writer(Duration::from_millis(10), |_| {}).unwrap();
        (j, r)
    }

    fn synced(j: &mut Journal) {
        j.sync(0, Duration::from_secs(10)).unwrap();
    }

    #[test]
    fn what_is_appended_comes_back_with_its_setups() {
        let dir = tempfile::tempdir().unwrap();
        let (mut j, r) = opened(dir.path());
        assert_eq!(r.points, 0);
        j.append(&setup(0), &points(3));
        j.append(&setup(7), &points(2));
        j.append(&setup(0), &points(1));
        synced(&mut j);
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
        let (mut j, _) = opened(dir.path());
        j.append(&setup(0), &points(10));
        synced(&mut j);
        let good = std::fs::metadata(j.path()).unwrap().len();
        j.append(&setup(0), &points(10));
        synced(&mut j);
        let path = j.path().to_path_buf();
        drop(j);
        let full = std::fs::metadata(&path).unwrap().len();
        // The process died halfway through writing the second record.
        let file = OpenOptions::new().write(true).open(&path).unwrap();
        file.set_len(full - 50).unwrap();
        let (mut j, r) = opened(dir.path());
        assert_eq!(r.points, 10);
        assert_eq!(r.truncated, Some((good, full - 50 - good)));
        assert_eq!(std::fs::metadata(&path).unwrap().len(), good);
        // And appending goes on from the good end.
        j.append(&setup(0), &points(1));
        synced(&mut j);
        drop(j);
        assert_eq!(read_dir(dir.path()).unwrap().points, 11);
    }

    #[test]
    fn damage_in_the_middle_is_set_aside_and_everything_after_it_kept() {
        let dir = tempfile::tempdir().unwrap();
        let (mut j, _) = opened(dir.path());
        for n in [4, 5, 6] {
            j.append(&setup(0), &points(n));
            synced(&mut j);
        }
        let path = j.path().to_path_buf();
        drop(j);
        let mut bytes = std::fs::read(&path).unwrap();
        // A flipped bit inside the second points record (the setup record
        // and the first points record come before it).
        let second = 8 + (4 + 1 + 102 + 9 + 4) + (4 + 1 + 8 + 4 * 28 + 4);
        bytes[second + 20] ^= 0x10;
        std::fs::write(&path, &bytes).unwrap();
        let (j, r) = opened(dir.path());
        assert_eq!(r.points, 4 + 6, "the records before and after the damage");
        assert_eq!(
            r.damaged,
            vec![(second as u64, (4 + 1 + 8 + 5 * 28 + 4) as u64)]
        );
        let aside = std::fs::read(dir.path().join("journal.damaged.0")).unwrap();
        assert_eq!(aside.len() as u64, r.damaged[0].1);
        drop(j);
        // The journal itself is clean now.
        let again = read_dir(dir.path()).unwrap();
        assert_eq!((again.points, again.damaged.len()), (10, 0));
    }

    #[test]
    fn other_files_are_refused_by_name() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join(FILE_NAME), b"ply\nformat ascii").unwrap();
        let e = read_dir(dir.path()).unwrap_err();
        assert!(e.to_string().contains("not a Fenestra journal"), "{e}");
    }
}
