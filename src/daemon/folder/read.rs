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
use crate::cloud::{Batch, Point, Pose, Setup};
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
        // A file that records no setup, or only setups at the origin, is
        // held whole: its setups are told by the order of its points once
        // all are in.
        let format = crate::io::resolve_format(path, None).ok();
        let mut tell = None;
        let mut held: Vec<Batch> = Vec::new();
        loop {
            let batch = match reader.next_batch() {
                Ok(Some(b)) => b,
                Ok(None) => break,
                Err(e) => {
                    taken.error = Some(e.to_string());
                    break;
                }
            };
            let tell = *tell.get_or_insert_with(|| {
                format.is_some_and(|f| !f.carries_setups() || batch.setup.pose.is_identity())
            });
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
            let batch = Batch {
                setup,
                points: batch.points,
            };
            if tell {
                held.push(batch);
            } else {
                self.tx.blocking_send(Arrival::Points(batch)).ok()?;
            }
        }
        let recorded = format.is_some_and(|f| f.carries_setups());
        if let Some(told) = told(&mut held, path, self.first_setup, recorded) {
            setups = told.iter().map(|b| (b.setup.id, b.setup.clone())).collect();
            held = told;
        }
        for batch in held {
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

/// The batches of a file that records no setup, or one whose format
/// records setups (`recorded`) all at the origin (`held`, every pose the
/// identity), as the setups the order of its points tells
/// ([`crate::fit::scan_order`]), each standing where it was told,
/// numbered from `first` and named after the file; `None` (`held` left
/// as it was) where the order tells none, or tells a recorded origin
/// (as `fenestra fit` takes them).
fn told(held: &mut Vec<Batch>, path: &Path, first: u32, recorded: bool) -> Option<Vec<Batch>> {
    if held.iter().any(|b| !b.setup.pose.is_identity()) {
        return None;
    }
    let xyz: Vec<[f64; 3]> = held
        .iter()
        .flat_map(|b| &b.points)
        .map(|p| p.xyz())
        .collect();
    let found = crate::fit::scan_order::setups(&xyz)
        .filter(|found| !recorded || crate::fit::scan_order::away_from_origin(found))?;
    drop(xyz);
    let points: Vec<Point> = std::mem::take(held)
        .into_iter()
        .flat_map(|b| b.points)
        .collect();
    let file = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    tracing::warn!(
        "{}: {} setup(s) told by the order of its points (the file records no scanner \
         position, or only the origin)",
        path.display(),
        found.len()
    );
    let batches = found.into_iter().zip(first..).flat_map(|(s, id)| {
        let setup = Arc::new(Setup {
            id,
            name: Some(format!("{file}: setup {}, told by its order", id - first)),
            pose: Pose::from_heading(0.0, s.at),
            scale: None,
        });
        points[s.points]
            .chunks(crate::io::BATCH_POINTS)
            .map(move |c| Batch {
                setup: setup.clone(),
                points: c.to_vec(),
            })
            .collect::<Vec<_>>()
    });
    Some(batches.collect())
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
