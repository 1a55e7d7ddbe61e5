//! The point model every stage shares: setups (scanner positions) with their
//! poses, points in the project frame, and the batches readers stream them in.
//!
//! Coordinates are `f64` throughout: survey grids put eastings near 500 000 m
//! and northings near 5 000 000 m, where `f32` keeps only decimetres.

mod bounds;
mod pose;
mod scan;
mod summary;

pub use bounds::{BoundingBox, Range};
pub use pose::{NotRigid, Pose};
pub use scan::{Scan, SetupPoints};
pub use summary::{SetupSummary, Summary};

use std::sync::Arc;

/// One return, in the project frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    /// Normalised to 0..1 for formats that define a range (PTX, PTS, LAS,
    /// E57); the file's own value for formats that do not (XYZ, PLY, PCD).
    pub intensity: Option<f32>,
    pub rgb: Option<[u8; 3]>,
}

impl Point {
    pub fn new(x: f64, y: f64, z: f64) -> Point {
        Point {
            x,
            y,
            z,
            intensity: None,
            rgb: None,
        }
    }

    pub fn xyz(&self) -> [f64; 3] {
        [self.x, self.y, self.z]
    }

    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.z.is_finite()
    }
}

/// A scanner position: where the instrument stood and how it was turned.
#[derive(Debug, Clone, PartialEq)]
pub struct Setup {
    /// Unique within a scan; readers number setups from 0 in file order.
    pub id: u32,
    pub name: Option<String>,
    /// Scanner frame to project frame.
    pub pose: Pose,
    /// When the file's own transform was not rigid (a PTX matrix after a
    /// unit conversion, say): the scale it applied besides `pose`, along
    /// the scanner's axes. The points are placed by the file's transform.
    pub scale: Option<[f64; 3]>,
}

impl Setup {
    pub fn new(id: u32, pose: Pose) -> Setup {
        Setup {
            id,
            name: None,
            pose,
            scale: None,
        }
    }
}

/// A chunk of points that all belong to one setup. Readers yield these so a
/// file is never held whole in memory twice and consumers can start early.
#[derive(Debug, Clone)]
pub struct Batch {
    pub setup: Arc<Setup>,
    pub points: Vec<Point>,
}

/// Points a reader left out, and why. Counted, never silently dropped.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct SkipCounts {
    /// No return: PTX zero rows, E57 records without a valid coordinate.
    pub missing: u64,
    /// Flagged invalid by the file (E57 invalid state).
    pub invalid: u64,
    /// NaN or infinite coordinates.
    pub non_finite: u64,
}

impl SkipCounts {
    pub fn total(&self) -> u64 {
        self.missing + self.invalid + self.non_finite
    }
}
