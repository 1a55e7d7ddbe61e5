//! Reading one file of the watched folder into the fitting stage, on a
//! blocking thread: its setups renumbered after every setup already
//! taken (each file numbers its own from 0), their poses kept, its
//! progress in the link's counters, and what came of it as a
//! [`TakenFile`].

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::Ordering;

use rustc_hash::FxHashMap;
use tokio::sync::mpsc;

use super::{Stamp, TakenFile};
use crate::cloud::Setup;
use crate::daemon::arrival::Arrival;
use crate::scanner::link::LinkCounters;

/// What one file's reading needs.
pub struct Reading<'a> {
    pub tx: &'a mpsc::Sender<Arrival>,
    pub counters: &'a LinkCounters,
    /// The id its first setup gets.
    pub first_setup: u32,
}

impl Reading<'_> {
    /// Reads `path` (already identified by `stamp` and `hash`) to its end
    /// or its first error; every point read before an error is kept.
    /// `None` when the fitting stage has gone.
    pub fn file(&self, path: &Path, stamp: Stamp, hash: [u8; 32]) -> Option<TakenFile> {
        let mut taken = TakenFile {
            path: path.display().to_string(),
            size: stamp.0,
            modified_ns: stamp.1,
            hash,
            setups: 0,
            points: 0,
            error: None,
        };
        let mut reader = match crate::io::open(path, None) {
            Ok(r) => r,
            Err(e) => {
                taken.error = Some(e.to_string());
                return Some(taken);
            }
        };
        let c = self.counters;
        let mut setups: FxHashMap<u32, Arc<Setup>> = FxHashMap::default();
        loop {
            let batch = match reader.next_batch() {
                Ok(Some(b)) => b,
                Ok(None) => break,
                Err(e) => {
                    taken.error = Some(e.to_string());
                    break;
                }
            };
            let next = self.first_setup + setups.len() as u32;
            let setup = setups
                .entry(batch.setup.id)
                .or_insert_with(|| renumbered(&batch.setup, next, path))
                .clone();
            c.setup.store(u64::from(setup.id), Ordering::Relaxed);
            let progress = reader.progress();
            c.setup_frames
                .store(progress.total.unwrap_or(stamp.0), Ordering::Relaxed);
            c.setup_frames_done.store(progress.done, Ordering::Relaxed);
            c.frames.fetch_add(1, Ordering::Relaxed);
            c.points
                .fetch_add(batch.points.len() as u64, Ordering::Relaxed);
            taken.points += batch.points.len() as u64;
            let batch = crate::cloud::Batch {
                setup,
                points: batch.points,
            };
            self.tx.blocking_send(Arrival::Points(batch)).ok()?;
        }
        taken.setups = setups.len() as u32;
        c.setups_done
            .fetch_add(u64::from(taken.setups), Ordering::Relaxed);
        if taken.error.is_none() {
            c.setup_frames_done
                .store(c.setup_frames.load(Ordering::Relaxed), Ordering::Relaxed);
        }
        if setups.values().any(|s| s.pose.is_identity()) {
            tracing::warn!(
                "{}: a setup without a scanner position: taken as standing at the origin",
                path.display()
            );
        }
        Some(taken)
    }
}

/// A file's setup under the daemon's own number, named after the file.
fn renumbered(setup: &Setup, id: u32, path: &Path) -> Arc<Setup> {
    let file = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = match &setup.name {
        Some(n) => format!("{file}: {n}"),
        None if setup.id == 0 => file,
        None => format!("{file}: setup {}", setup.id),
    };
    Arc::new(Setup {
        id,
        name: Some(name),
        ..setup.clone()
    })
}
