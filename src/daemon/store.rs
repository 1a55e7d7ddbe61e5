//! The point store: every point the fitting stage keeps, one per voxel, so
//! memory grows with the surface seen and not with minutes of scanning. It
//! still counts every point received. Points of all setups meet in the
//! project frame; each remembers its setup (for beams and for export).

use std::sync::Arc;

use rustc_hash::{FxHashMap, FxHashSet};

use crate::cloud::{Batch, Point, Scan, Setup};
use crate::fit::FitInput;

pub struct Store {
    voxel: f64,
    occupied: FxHashSet<(i32, i32, i32)>,
    /// Points, their setup (index into `setups`) and the scanner positions,
    /// in the form the fitting takes.
    pub input: FitInput,
    /// Per point; NaN where the scanner gave none.
    pub intensity: Vec<f32>,
    pub setups: Vec<Arc<Setup>>,
    index_of: FxHashMap<u32, u32>,
    /// Points offered, kept or not.
    pub received: u64,
}

impl Store {
    pub fn new(voxel: f64) -> Store {
        Store {
            voxel,
            occupied: FxHashSet::default(),
            input: FitInput::default(),
            intensity: Vec::new(),
            setups: Vec::new(),
            index_of: FxHashMap::default(),
            received: 0,
        }
    }

    pub fn len(&self) -> usize {
        self.input.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.input.points.is_empty()
    }

    /// Index of a setup, adding it when new. Returns whether it was new.
    pub fn setup(&mut self, setup: &Arc<Setup>) -> (u32, bool) {
        if let Some(&i) = self.index_of.get(&setup.id) {
            return (i, false);
        }
        let i = self.setups.len() as u32;
        self.index_of.insert(setup.id, i);
        self.setups.push(setup.clone());
        let t = setup.pose.translation;
        self.input.setups.push([t.x, t.y, t.z]);
        (i, true)
    }

    /// Keeps the batch's points that fall in empty voxels; returns them
    /// (for the journal and the incremental fit).
    pub fn insert(&mut self, batch: &Batch) -> Vec<Point> {
        let (setup, _) = self.setup(&batch.setup);
        self.received += batch.points.len() as u64;
        let inv = 1.0 / self.voxel;
        let mut kept = Vec::new();
        for p in &batch.points {
            if !p.is_finite() {
                continue;
            }
            // Saturating casts: ±21 000 km at 1 cm, far beyond any survey.
            let key = (
                (p.x * inv).floor() as i32,
                (p.y * inv).floor() as i32,
                (p.z * inv).floor() as i32,
            );
            if self.occupied.insert(key) {
                self.input.points.push(p.xyz());
                self.input.setup_of.push(setup);
                self.intensity.push(p.intensity.unwrap_or(f32::NAN));
                kept.push(*p);
            }
        }
        kept
    }

    /// The stored points as a scan, setup by setup (for export).
    pub fn to_scan(&self) -> Scan {
        let mut scan = Scan::default();
        for (i, setup) in self.setups.iter().enumerate() {
            let points = (0..self.len())
                .filter(|&k| self.input.setup_of[k] == i as u32)
                .map(|k| {
                    let [x, y, z] = self.input.points[k];
                    let intensity = Some(self.intensity[k]).filter(|v| !v.is_nan());
                    Point {
                        x,
                        y,
                        z,
                        intensity,
                        rgb: None,
                    }
                })
                .collect();
            scan.setups.push(crate::cloud::SetupPoints {
                setup: (**setup).clone(),
                points,
            });
        }
        scan
    }

    /// Bytes held per stored point, roughly (for the benchmark).
    pub fn bytes_per_point(&self) -> f64 {
        let per = std::mem::size_of::<[f64; 3]>() + 4 + 4;
        let hash = self.occupied.capacity() * (std::mem::size_of::<(i32, i32, i32)>() + 1);
        let vecs = self.input.points.capacity() * per;
        (hash + vecs) as f64 / self.len().max(1) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloud::Pose;

    fn batch(setup: u32, points: &[[f64; 3]]) -> Batch {
        Batch {
            setup: Arc::new(Setup::new(setup, Pose::identity())),
            points: points
                .iter()
                .map(|p| Point::new(p[0], p[1], p[2]))
                .collect(),
        }
    }

    #[test]
    fn one_point_per_voxel_but_every_point_counted() {
        let mut store = Store::new(0.01);
        let kept = store.insert(&batch(0, &[[0.001, 0.0, 0.0], [0.002, 0.003, 0.004]]));
        assert_eq!(kept.len(), 1);
        let kept = store.insert(&batch(1, &[[0.0015, 0.0, 0.0], [0.5, 0.0, 0.0]]));
        assert_eq!(kept.len(), 1);
        assert_eq!((store.len(), store.received), (2, 4));
        assert_eq!(store.setups.len(), 2);
        assert_eq!(store.input.setup_of, vec![0, 1]);
    }

    #[test]
    fn negative_coordinates_have_their_own_voxels() {
        let mut store = Store::new(0.01);
        store.insert(&batch(0, &[[-0.001, 0.0, 0.0], [0.001, 0.0, 0.0]]));
        assert_eq!(store.len(), 2);
    }

    #[test]
    fn the_scan_keeps_setups_and_their_points() {
        let mut store = Store::new(0.01);
        store.insert(&batch(3, &[[1.0, 0.0, 0.0]]));
        store.insert(&batch(5, &[[2.0, 0.0, 0.0], [3.0, 0.0, 0.0]]));
        let scan = store.to_scan();
        let ids: Vec<u32> = scan.setups.iter().map(|s| s.setup.id).collect();
        assert_eq!(ids, vec![3, 5]);
        assert_eq!(scan.point_count(), 3);
    }
}
