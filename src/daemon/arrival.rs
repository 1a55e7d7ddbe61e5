//! What reaches the fitting stage from a source, in order: points, and
//! from the folder source also that a file was taken whole (journaled
//! after its points) and that nothing more is waiting (a refit over
//! everything, then a complete plan).

use super::folder::TakenFile;
use crate::cloud::Batch;

#[derive(Debug)]
pub enum Arrival {
    Points(Batch),
    /// A file's points are all in (or all it had before its error).
    Taken(TakenFile),
    /// Every file found so far is in: refit over everything and say the
    /// plan is complete until more arrive.
    Idle,
}

impl From<Batch> for Arrival {
    fn from(b: Batch) -> Arrival {
        Arrival::Points(b)
    }
}
