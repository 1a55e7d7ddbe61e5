//! Which files in the watched folder are complete and may be read. Pure:
//! it is told what the folder holds and what was renamed in, and says
//! what is ready, so the rules are tested without a file system.
//!
//! A file is taken only when it is complete: dotfiles, `*.part` and
//! `*.tmp` are never taken (the names copy tools write under); a file is
//! ready once it was renamed in, or once its size and modification time
//! have not changed for the settle time.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use super::Stamp;

/// Whether a name in the folder may ever be taken.
pub fn eligible(path: &Path) -> bool {
    let Some(name) = path.file_name().and_then(|n| n.to_str()) else {
        return false;
    };
    let lower = name.to_ascii_lowercase();
    !(name.starts_with('.') || lower.ends_with(".part") || lower.ends_with(".tmp"))
        && crate::io::Format::from_path(path).is_some()
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Seen {
    stamp: Stamp,
    /// Since when the stamp has been the same.
    since: Instant,
    renamed: bool,
}

#[derive(Debug)]
pub struct Readiness {
    settle: Duration,
    /// Files seen and not yet taken.
    waiting: HashMap<PathBuf, Seen>,
    /// Files taken, with the stamp they had: a new stamp is a new file.
    taken: HashMap<PathBuf, Stamp>,
}

impl Readiness {
    pub fn new(settle: Duration) -> Readiness {
        Readiness {
            settle,
            waiting: HashMap::new(),
            taken: HashMap::new(),
        }
    }

    /// A rename into the folder ended at `path`: complete at once.
    pub fn renamed_in(&mut self, path: &Path, stamp: Stamp, now: Instant) {
        if eligible(path) && self.taken.get(path) != Some(&stamp) {
            self.waiting.insert(
                path.to_path_buf(),
                Seen {
                    stamp,
                    since: now,
                    renamed: true,
                },
            );
        }
    }

    /// What the folder holds now (regular files and their stamps); returns
    /// the files ready to be taken with their stamps, oldest first, and
    /// forgets files gone.
    pub fn update(&mut self, files: &[(PathBuf, Stamp)], now: Instant) -> Vec<(PathBuf, Stamp)> {
        let present: std::collections::HashSet<&PathBuf> = files.iter().map(|(p, _)| p).collect();
        self.waiting.retain(|p, _| present.contains(p));
        self.taken.retain(|p, _| present.contains(p));
        for (path, stamp) in files {
            if !eligible(path) || self.taken.get(path) == Some(stamp) {
                continue;
            }
            let seen = self.waiting.entry(path.clone()).or_insert(Seen {
                stamp: *stamp,
                since: now,
                renamed: false,
            });
            if seen.stamp != *stamp {
                // Still being written.
                *seen = Seen {
                    stamp: *stamp,
                    since: now,
                    renamed: false,
                };
            }
        }
        let mut ready: Vec<(PathBuf, Stamp)> = self
            .waiting
            .iter()
            .filter(|(_, s)| s.renamed || now.duration_since(s.since) >= self.settle)
            .map(|(p, s)| (p.clone(), s.stamp))
            .collect();
        ready.sort_by(|a, b| (a.1.1, &a.0).cmp(&(b.1.1, &b.0)));
        ready
    }

    /// Files seen that are not ready yet.
    pub fn pending(&self) -> usize {
        self.waiting.len()
    }

    /// `path` was taken with `stamp` (or found taken before): not again
    /// while it keeps that stamp.
    pub fn taken(&mut self, path: &Path, stamp: Stamp) {
        self.waiting.remove(path);
        self.taken.insert(path.to_path_buf(), stamp);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SETTLE: Duration = Duration::from_secs(2);

    fn file(name: &str, size: u64) -> (PathBuf, Stamp) {
        (PathBuf::from(format!("/scans/{name}")), (size, size as i64))
    }

    #[test]
    fn partial_hidden_and_unknown_names_are_never_taken() {
        for name in [".a.ptx", "a.ptx.part", "a.e57.tmp", "notes.doc", "a.PART"] {
            assert!(!eligible(Path::new(name)), "{name}");
        }
        for name in ["a.ptx", "setup 2.E57", "b.laz", "c.xyz"] {
            assert!(eligible(Path::new(name)), "{name}");
        }
    }

    #[test]
    fn a_growing_file_waits_until_it_has_settled() {
        let mut r = Readiness::new(SETTLE);
        let t = Instant::now();
        assert!(r.update(&[file("a.ptx", 10)], t).is_empty());
        assert!(
            r.update(&[file("a.ptx", 20)], t + SETTLE).is_empty(),
            "it grew"
        );
        let ready = r.update(&[file("a.ptx", 20)], t + SETTLE * 2);
        assert_eq!(ready, vec![file("a.ptx", 20)]);
    }

    #[test]
    fn a_file_renamed_in_is_ready_at_once_and_taken_once() {
        let mut r = Readiness::new(SETTLE);
        let t = Instant::now();
        let (path, stamp) = file("b.ptx", 10);
        r.renamed_in(&path, stamp, t);
        assert_eq!(
            r.update(&[(path.clone(), stamp)], t),
            vec![(path.clone(), stamp)]
        );
        r.taken(&path, stamp);
        assert!(
            r.update(&[(path.clone(), stamp)], t + SETTLE * 3)
                .is_empty()
        );
        assert_eq!(r.pending(), 0);
        // Written again under the same name: a new file.
        let newer = (11, 11);
        assert!(
            r.update(&[(path.clone(), newer)], t + SETTLE * 4)
                .is_empty()
        );
        assert_eq!(
            r.update(&[(path.clone(), newer)], t + SETTLE * 5),
            vec![(path, newer)]
        );
    }
}
