//! The journal's own thread: it writes the records the fitting thread
//! hands it, calls `fdatasync` at its pace, and only then reports points
//! durable. Everything written since the last successful sync is kept in
//! memory, so that no fault loses it:
//!
//! - a failed write or sync rolls the file back to that sync's end (a
//!   whole record), reports the journal `failed` with the error, and
//!   counts nothing more as stored;
//! - at every tick it then reopens the file, rolls it back again, writes
//!   the kept bytes and syncs: once that works, the journal is healthy
//!   and every point in it durable. A sync that failed is never trusted
//!   to have kept what came before it: the bytes are written again.

use std::fs::{File, OpenOptions};
use std::io::{Seek, SeekFrom, Write};
use std::path::PathBuf;
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, RecvTimeoutError, Sender};

/// What the writer hears from the fitting thread.
pub enum Message {
    /// Whole records, and how many points the journal holds with them.
    Records { bytes: Vec<u8>, points: u64 },
    /// Sync now and say how it went.
    Sync(Sender<Result<(), String>>),
}

/// What the writer tells the daemon.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// This many points are on the disk.
    Durable(u64),
    /// Writing or syncing failed; nothing more counts as stored.
    Failed(String),
    /// The journal works again.
    Recovered,
}

/// More kept in memory than this while the disk fails, and further
/// records are dropped (and never counted as stored).
const MAX_KEPT: usize = 512 << 20;
/// Memory kept for the records between two syncs once they are synced
/// (a tenth of a second at the fastest scanner's pace).
const KEPT_CAPACITY: usize = 8 << 20;

pub struct Writer {
    path: PathBuf,
    file: Option<File>,
    /// The file's length at the last successful sync.
    durable_len: u64,
    /// Records after it, and how many of their bytes are in the file.
    kept: Vec<u8>,
    written: usize,
    /// Points the journal holds with `kept`.
    points: u64,
    failed: Option<String>,
    /// Records were dropped: the journal can never be whole again.
    overflowed: bool,
}

impl Writer {
    /// The writer of the journal at `path`, open as `file` and `len`
    /// bytes long, all synced, holding `points` points.
    pub fn new(path: PathBuf, file: File, len: u64, points: u64) -> Writer {
        Writer {
            path,
            file: Some(file),
            durable_len: len,
            kept: Vec::new(),
            written: 0,
            points,
            failed: None,
            overflowed: false,
        }
    }

    /// Runs until the fitting thread's sender goes, syncing every `every`
    /// whether or not records keep coming (a fast scanner never pauses).
    pub fn run(mut self, messages: Receiver<Message>, every: Duration, report: impl Fn(Event)) {
        let mut last_sync = Instant::now();
        loop {
            let wait = every.saturating_sub(last_sync.elapsed());
            match messages.recv_timeout(wait) {
                Ok(Message::Records { bytes, points }) => self.take(bytes, points, &report),
                Ok(Message::Sync(reply)) => {
                    let _ = reply.send(self.sync(&report));
                    last_sync = Instant::now();
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => {
                    let _ = self.sync(&report);
                    return;
                }
            }
            if last_sync.elapsed() >= every {
                let _ = self.sync(&report);
                last_sync = Instant::now();
            }
        }
    }

    fn take(&mut self, bytes: Vec<u8>, points: u64, report: &impl Fn(Event)) {
        if self.overflowed || self.kept.len() + bytes.len() > MAX_KEPT {
            if !self.overflowed {
                self.overflowed = true;
                report(Event::Failed(format!(
                    "{}: over {} MiB unwritten; later points are not journaled",
                    self.path.display(),
                    MAX_KEPT >> 20
                )));
            }
            return;
        }
        self.kept.extend_from_slice(&bytes);
        self.points = points;
        self.write(report);
    }

    /// What is kept and not yet in the file, into it.
    fn write(&mut self, report: &impl Fn(Event)) {
        if self.failed.is_some() {
            return;
        }
        let Some(file) = self.file.as_mut() else {
            return;
        };
        match file.write_all(&self.kept[self.written..]) {
            Ok(()) => self.written = self.kept.len(),
            Err(e) => self.fail(format!("write: {e}"), report),
        }
    }

    fn sync(&mut self, report: &impl Fn(Event)) -> Result<(), String> {
        if self.failed.is_some() {
            self.recover(report);
        }
        self.write(report);
        if let Some(why) = &self.failed {
            return Err(why.clone());
        }
        if self.kept.is_empty() {
            return Ok(());
        }
        let Some(file) = self.file.as_ref() else {
            return Err("no journal file".into());
        };
        match file.sync_data() {
            Ok(()) => {
                self.durable_len += self.kept.len() as u64;
                self.forget_kept();
                report(Event::Durable(self.points));
                Ok(())
            }
            Err(e) => {
                let why = format!("fdatasync: {e}");
                self.fail(why.clone(), report);
                Err(why)
            }
        }
    }

    /// What was kept is on the disk: let it go, and the memory a long
    /// outage grew too.
    fn forget_kept(&mut self) {
        self.kept.clear();
        self.kept.shrink_to(KEPT_CAPACITY);
        self.written = 0;
    }

    /// Rolls the file back to the last sync's end and stops counting.
    fn fail(&mut self, why: String, report: &impl Fn(Event)) {
        let why = format!("{}: {why}", self.path.display());
        tracing::error!("journal failed: {why}; retrying");
        if let Some(file) = self.file.take() {
            let _ = file.set_len(self.durable_len);
        }
        self.written = 0;
        self.failed = Some(why.clone());
        report(Event::Failed(why));
    }

    /// Reopens the file and writes and syncs what is kept; healthy again
    /// when that works.
    fn recover(&mut self, report: &impl Fn(Event)) {
        let attempt = || -> std::io::Result<File> {
            let mut file = OpenOptions::new().write(true).open(&self.path)?;
            file.set_len(self.durable_len)?;
            file.seek(SeekFrom::Start(self.durable_len))?;
            file.write_all(&self.kept)?;
            file.sync_data()?;
            Ok(file)
        };
        match attempt() {
            Ok(file) => {
                tracing::info!("journal {}: recovered", self.path.display());
                self.file = Some(file);
                self.durable_len += self.kept.len() as u64;
                self.forget_kept();
                self.failed = None;
                report(Event::Recovered);
                report(Event::Durable(self.points));
            }
            Err(e) => {
                let why = format!("{}: reopening: {e}", self.path.display());
                if self.failed.as_ref() != Some(&why) {
                    report(Event::Failed(why.clone()));
                }
                self.failed = Some(why);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::{Arc, Mutex};

    #[test]
    fn a_failed_write_counts_nothing_until_the_reopened_file_has_every_record() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("journal.fnj");
        std::fs::write(&path, b"HEAD").unwrap();
        // A handle that cannot write: the disk refusing.
        let read_only = File::open(&path).unwrap();
        let events = Arc::new(Mutex::new(Vec::new()));
        let seen = events.clone();
        let report = move |e: Event| seen.lock().unwrap().push(e);
        let (tx, rx) = crossbeam_channel::unbounded();
        let writer = Writer::new(path.clone(), read_only, 4, 0);
        let thread = std::thread::spawn(move || writer.run(rx, Duration::from_secs(3600), report));
        tx.send(Message::Records {
            bytes: b"one record".to_vec(),
            points: 7,
        })
        .unwrap();
        let (reply, answer) = crossbeam_channel::bounded(1);
        tx.send(Message::Sync(reply)).unwrap();
        assert_eq!(answer.recv().unwrap(), Ok(()));
        drop(tx);
        thread.join().unwrap();
        let events = events.lock().unwrap();
        assert!(matches!(&events[0], Event::Failed(why) if why.contains("write")));
        assert_eq!(events[1..], [Event::Recovered, Event::Durable(7)]);
        assert_eq!(std::fs::read(&path).unwrap(), b"HEADone record");
    }

    #[test]
    fn records_that_never_pause_are_still_synced_at_the_writers_pace() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("journal.fnj");
        let file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .unwrap();
        let (events_tx, events) = crossbeam_channel::unbounded();
        let report = move |e: Event| events_tx.send(e).unwrap();
        // A bounded channel, as the daemon's: the sender waits on the writer.
        let (tx, rx) = crossbeam_channel::bounded(1);
        let writer = Writer::new(path.clone(), file, 0, 0);
        let every = Duration::from_millis(20);
        let thread = std::thread::spawn(move || writer.run(rx, every, report));
        let mut sent = 0;
        // Records every millisecond, far more often than the syncs, until
        // one is reported durable (at most 30 s, so the test always ends).
        let durable = loop {
            sent += 1;
            tx.send(Message::Records {
                bytes: vec![1; 16],
                points: sent,
            })
            .unwrap();
            if let Ok(Event::Durable(n)) = events.try_recv() {
                break n;
            }
            assert!(sent < 30_000, "no sync while records kept coming");
            std::thread::sleep(Duration::from_millis(1));
        };
        assert!(durable >= 1 && durable <= sent);
        drop(tx);
        thread.join().unwrap();
        assert_eq!(std::fs::read(&path).unwrap().len() as u64, 16 * sent);
    }
}
