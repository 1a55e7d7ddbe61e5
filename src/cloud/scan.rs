//! A whole scan in memory, for writers and tests: setups with their points.

use super::{Batch, BoundingBox, Point, Setup};

#[derive(Debug, Clone, PartialEq)]
pub struct SetupPoints {
    pub setup: Setup,
    pub points: Vec<Point>,
}

#[derive(Debug, Clone, Default, PartialEq)]
pub struct Scan {
    pub setups: Vec<SetupPoints>,
}

impl Scan {
    /// Appends a batch, keeping setups in the order they first appear.
    pub fn push(&mut self, batch: Batch) {
        match self
            .setups
            .iter_mut()
            .find(|s| s.setup.id == batch.setup.id)
        {
            Some(s) => s.points.extend(batch.points),
            None => self.setups.push(SetupPoints {
                setup: (*batch.setup).clone(),
                points: batch.points,
            }),
        }
    }

    pub fn point_count(&self) -> usize {
        self.setups.iter().map(|s| s.points.len()).sum()
    }

    pub fn points(&self) -> impl Iterator<Item = &Point> {
        self.setups.iter().flat_map(|s| s.points.iter())
    }

    pub fn bounding_box(&self) -> Option<BoundingBox> {
        BoundingBox::of(self.points())
    }

    pub fn has_intensity(&self) -> bool {
        self.points().any(|p| p.intensity.is_some())
    }

    pub fn has_rgb(&self) -> bool {
        self.points().any(|p| p.rgb.is_some())
    }
}
