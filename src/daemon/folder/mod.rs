//! `--scanner dir://PATH`: setups taken as files dropped into a folder, for
//! the scanners that give a field laptop files rather than a stream (a
//! Leica RTC360's or a FARO's export, a copy from the instrument's card).
//! Any readable format; a file is taken once it is complete
//! ([`ready`]), read on a blocking thread ([`read`]), and recorded in the
//! journal after its points ([`TakenFile`]), so a restart takes none
//! twice. A file that fails to read is reported (ERROR to clients, STATUS
//! `files_failed`) and the rest goes on.
//!
//! Changes are noticed through inotify (the `notify` crate) and, since a
//! network mount tells inotify nothing of other machines' writes, also by
//! listing the folder every `poll` (the only way on NFS, SMB and FUSE
//! mounts, and whenever inotify cannot be had).

pub mod read;
pub mod ready;
pub mod taken;

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use notify::Watcher;
use tokio::sync::{broadcast, mpsc, watch};

pub use taken::{Stamp, TakenFile};

use super::arrival::Arrival;
use crate::scanner::link::{Control, LinkCounters, LinkState};
use ready::Readiness;

/// The folder of a `dir://PATH` address.
pub fn folder_address(address: &str) -> Option<PathBuf> {
    address.strip_prefix("dir://").map(PathBuf::from)
}

/// How the folder is watched.
#[derive(Debug, Clone)]
pub struct FolderConfig {
    pub path: PathBuf,
    /// A file not renamed in is taken once unchanged this long.
    pub settle: Duration,
    /// The folder is listed this often (inotify or not).
    pub poll: Duration,
}

/// A file that could not be read (STATUS `files_failed`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FailedFile {
    pub path: String,
    pub error: String,
}

/// What the folder source tells STATUS and the clients.
#[derive(Debug)]
pub struct FolderReport {
    pub files_taken: AtomicU64,
    /// The latest failures, at most [`FAILURES_KEPT`].
    pub failed: Mutex<Vec<FailedFile>>,
    /// Each failure, to every client as an ERROR.
    pub errors: broadcast::Sender<String>,
}

pub const FAILURES_KEPT: usize = 32;

impl Default for FolderReport {
    fn default() -> Self {
        FolderReport {
            files_taken: AtomicU64::new(0),
            failed: Mutex::new(Vec::new()),
            errors: broadcast::channel(16).0,
        }
    }
}

impl FolderReport {
    fn failure(&self, file: &TakenFile, error: &str) {
        let message = format!("{}: {error}", file.path);
        tracing::error!("folder: {message}; the rest goes on");
        let _ = self.errors.send(message);
        if let Ok(mut failed) = self.failed.lock() {
            if failed.len() == FAILURES_KEPT {
                failed.remove(0);
            }
            failed.push(FailedFile {
                path: file.path.clone(),
                error: error.to_string(),
            });
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum FolderError {
    #[error("folder {path}: {source}")]
    Unreadable {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("folder {0}: not a directory")]
    NotADirectory(PathBuf),
}

/// The folder source: everything it keeps between files.
pub struct Folder {
    pub config: FolderConfig,
    /// Files the journal says were taken.
    pub journaled: Vec<TakenFile>,
    /// The id the next setup gets (after every journaled one).
    pub next_setup: u32,
    pub counters: Arc<LinkCounters>,
    pub report: Arc<FolderReport>,
}

impl Folder {
    /// Watches the folder for the daemon's life; returns only on an error
    /// (the folder cannot be listed) or when the fitting stage has gone.
    pub async fn run(
        mut self,
        tx: mpsc::Sender<Arrival>,
        mut control: watch::Receiver<Control>,
    ) -> Result<usize, FolderError> {
        let path = self.config.path.clone();
        let meta = std::fs::metadata(&path).map_err(|source| FolderError::Unreadable {
            path: path.clone(),
            source,
        })?;
        if !meta.is_dir() {
            return Err(FolderError::NotADirectory(path));
        }
        let (events_tx, mut events) = mpsc::channel::<PathBuf>(1024);
        let _watcher = watch_renames(&path, events_tx);
        let mut readiness = Readiness::new(self.config.settle);
        let mut hashes: HashSet<[u8; 32]> = self.journaled.iter().map(|f| f.hash).collect();
        let mut ticker = tokio::time::interval(self.config.poll);
        ticker.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        let mut taken_since_idle = true;
        // Counted since the journal began, not since this start.
        let journaled_setups: u64 = self.journaled.iter().map(|f| u64::from(f.setups)).sum();
        self.counters
            .setups_done
            .store(journaled_setups, Ordering::Relaxed);
        self.report
            .files_taken
            .store(self.journaled.len() as u64, Ordering::Relaxed);
        self.counters.set_state(LinkState::Watching);
        let mut controlled = true;
        loop {
            tokio::select! {
                renamed = events.recv() => {
                    if let Some(p) = renamed
                        && let Ok(m) = std::fs::metadata(&p)
                        && m.is_file()
                    {
                        readiness.renamed_in(&p, taken::stamp(&m), Instant::now());
                    }
                }
                changed = control.changed(), if controlled => controlled = changed.is_ok(),
                _ = ticker.tick() => {}
            }
            // Stopped by the crew: files wait in the folder.
            if *control.borrow() == Control::Stop {
                self.counters.set_state(LinkState::Stopped);
                continue;
            }
            self.counters.set_state(LinkState::Watching);
            let files = list(&path)?;
            for (file, stamp) in readiness.update(&files, Instant::now()) {
                readiness.taken(&file, stamp);
                if self.journaled_as(&file, stamp) {
                    continue;
                }
                self.counters.set_state(LinkState::Scanning);
                match self.take(&file, stamp, &mut hashes, &tx).await {
                    Some(true) => taken_since_idle = true,
                    Some(false) => {}
                    None => return Ok(self.files_taken()),
                }
                self.counters.set_state(LinkState::Watching);
            }
            if taken_since_idle && readiness.pending() == 0 {
                taken_since_idle = false;
                if tx.send(Arrival::Idle).await.is_err() {
                    return Ok(self.files_taken());
                }
            }
        }
    }

    fn files_taken(&self) -> usize {
        self.report.files_taken.load(Ordering::Relaxed) as usize
    }

    /// The journal names this path with this size and time: taken before
    /// a restart, without hashing it again.
    fn journaled_as(&self, path: &Path, stamp: Stamp) -> bool {
        let name = path.display().to_string();
        self.journaled
            .iter()
            .any(|f| f.path == name && (f.size, f.modified_ns) == stamp)
    }

    /// Hashes and reads one file unless its content was taken before.
    /// `Some(true)`: taken; `Some(false)`: the same content again, or
    /// gone; `None`: the fitting stage has gone.
    async fn take(
        &mut self,
        path: &Path,
        stamp: Stamp,
        hashes: &mut HashSet<[u8; 32]>,
        tx: &mpsc::Sender<Arrival>,
    ) -> Option<bool> {
        let owned = path.to_path_buf();
        let hashed = tokio::task::spawn_blocking(move || taken::hash_file(&owned));
        let hash = match hashed.await.ok()? {
            Ok(h) => h,
            // Gone again before it could be read: nothing to take.
            Err(e) => {
                tracing::warn!("{}: {e}", path.display());
                return Some(false);
            }
        };
        if hashes.contains(&hash) {
            tracing::info!("{}: the same content was taken before", path.display());
            return Some(false);
        }
        let (owned, tx2, counters) = (path.to_path_buf(), tx.clone(), self.counters.clone());
        let first_setup = self.next_setup;
        let file = tokio::task::spawn_blocking(move || {
            let reading = read::Reading {
                tx: &tx2,
                counters: &counters,
                first_setup,
            };
            reading.file(&owned, stamp, hash)
        })
        .await
        .ok()??;
        hashes.insert(file.hash);
        self.next_setup += file.setups;
        self.report.files_taken.fetch_add(1, Ordering::Relaxed);
        match &file.error {
            Some(e) => self.report.failure(&file, e),
            None => tracing::info!(
                "{}: {} setups, {} points taken",
                file.path,
                file.setups,
                file.points
            ),
        }
        tx.send(Arrival::Taken(file)).await.ok()?;
        Some(true)
    }
}

/// The regular files directly in `dir`, with their stamps.
fn list(dir: &Path) -> Result<Vec<(PathBuf, Stamp)>, FolderError> {
    let entries = std::fs::read_dir(dir).map_err(|source| FolderError::Unreadable {
        path: dir.to_path_buf(),
        source,
    })?;
    Ok(entries
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let meta = e.metadata().ok()?;
            meta.is_file().then(|| (e.path(), taken::stamp(&meta)))
        })
        .collect())
}

/// Tells `renamed` of every file renamed (or moved) into `dir`, through
/// inotify; `None` (listing alone) on a network mount or where inotify
/// cannot be had.
fn watch_renames(dir: &Path, renamed: mpsc::Sender<PathBuf>) -> Option<notify::RecommendedWatcher> {
    if network_mount(dir) {
        tracing::info!(
            "folder {}: a network mount: listed every poll, inotify would miss other machines' writes",
            dir.display()
        );
        return None;
    }
    let handler = move |event: notify::Result<notify::Event>| {
        use notify::event::{EventKind, ModifyKind, RenameMode};
        let Ok(event) = event else { return };
        let path = match event.kind {
            EventKind::Modify(ModifyKind::Name(RenameMode::To)) => event.paths.first(),
            EventKind::Modify(ModifyKind::Name(RenameMode::Both)) => event.paths.get(1),
            _ => None,
        };
        if let Some(p) = path {
            // Never blocks inotify's thread; the listing catches up.
            let _ = renamed.try_send(p.clone());
        }
    };
    let mut watcher = match notify::recommended_watcher(handler) {
        Ok(w) => w,
        Err(e) => {
            tracing::warn!("folder {}: no inotify ({e}): listing only", dir.display());
            return None;
        }
    };
    if let Err(e) = watcher.watch(dir, notify::RecursiveMode::NonRecursive) {
        tracing::warn!("folder {}: no inotify ({e}): listing only", dir.display());
        return None;
    }
    Some(watcher)
}

/// NFS, SMB/CIFS, FUSE (sshfs) and 9p: writes from elsewhere raise no
/// inotify event.
fn network_mount(dir: &Path) -> bool {
    use nix::sys::statfs::{FUSE_SUPER_MAGIC, FsType, NFS_SUPER_MAGIC, SMB_SUPER_MAGIC, statfs};
    const CIFS: i64 = 0xFF53_4D42;
    const SMB2: i64 = 0xFE53_4D42;
    const V9FS: i64 = 0x0102_1997;
    let Ok(fs) = statfs(dir) else { return false };
    let t = fs.filesystem_type();
    [NFS_SUPER_MAGIC, SMB_SUPER_MAGIC, FUSE_SUPER_MAGIC].contains(&t)
        || [CIFS, SMB2, V9FS].iter().any(|m| t == FsType(*m as _))
}
