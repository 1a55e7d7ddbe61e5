//! The point store: every point the fitting stage keeps, one per voxel, so
//! memory grows with the surface seen and not with minutes of scanning. It
//! still counts every point received. Points of all setups meet in the
//! project frame; each remembers its setup (for beams through windows).
//!
//! Points live in fixed-size chunks shared by `Arc`, so a refit's snapshot
//! costs the fitting stage a list of pointers and a copy of one partial
//! chunk; the refit thread does the rest.

use std::sync::Arc;

use rustc_hash::{FxHashMap, FxHashSet};

use super::coverage;
use crate::cloud::{Batch, Setup};
use crate::fit::FitInput;

const CHUNK: usize = 1 << 16;
/// The voxel set is split so that no single rehash (which moves every
/// entry of a set) stalls the fitting stage for long: each is 1/64th.
const SHARDS: usize = 64;

#[derive(Debug, Default, Clone)]
pub struct Chunk {
    pub points: Vec<[f64; 3]>,
    /// Index into the store's setups, per point.
    pub setup_of: Vec<u32>,
}

pub struct Store {
    voxel: f64,
    occupied: Vec<FxHashSet<(i32, i32, i32)>>,
    full: Vec<Arc<Chunk>>,
    tail: Chunk,
    len: usize,
    pub setups: Vec<Arc<Setup>>,
    /// Scanner positions, per setup.
    pub positions: Vec<[f64; 3]>,
    index_of: FxHashMap<u32, u32>,
    /// Points offered, kept or not.
    pub received: u64,
    /// Plan extent of the stored points: `[x_min, y_min, x_max, y_max]`.
    pub extent: [f64; 4],
    /// Stored points per coverage cell.
    pub coverage: coverage::Counts,
}

/// The store as it stood at one moment, for a refit on another thread.
pub struct Frozen {
    chunks: Vec<Arc<Chunk>>,
    tail: Chunk,
    positions: Vec<[f64; 3]>,
}

impl Frozen {
    pub fn len(&self) -> usize {
        self.chunks.len() * CHUNK + self.tail.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The points in the form the fitting takes, in its plan-cell order
    /// (a copy: run it off the fitting stage's thread).
    pub fn to_fit_input(&self, cell: f64) -> FitInput {
        let at = |i: usize| match self.chunks.get(i / CHUNK) {
            Some(c) => (&**c, i % CHUNK),
            None => (&self.tail, i - self.chunks.len() * CHUNK),
        };
        crate::fit::cells::gather_in_cell_order(
            self.len(),
            |i| {
                let (c, k) = at(i);
                c.points[k]
            },
            |i| {
                let (c, k) = at(i);
                c.setup_of[k]
            },
            self.positions.clone(),
            cell,
        )
    }
}

impl Store {
    pub fn new(voxel: f64) -> Store {
        Store {
            voxel,
            occupied: vec![FxHashSet::default(); SHARDS],
            full: Vec::new(),
            tail: Chunk::default(),
            len: 0,
            setups: Vec::new(),
            positions: Vec::new(),
            index_of: FxHashMap::default(),
            received: 0,
            extent: [
                f64::INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::NEG_INFINITY,
            ],
            coverage: coverage::Counts::default(),
        }
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Setups that have brought points.
    pub fn setups(&self) -> usize {
        self.positions.len()
    }

    /// Index of a setup, adding it when new.
    fn setup(&mut self, setup: &Arc<Setup>) -> u32 {
        if let Some(&i) = self.index_of.get(&setup.id) {
            return i;
        }
        let i = self.setups.len() as u32;
        self.index_of.insert(setup.id, i);
        self.setups.push(setup.clone());
        let t = setup.pose.translation;
        self.positions.push([t.x, t.y, t.z]);
        i
    }

    /// Keeps the batch's points that fall in empty voxels; returns their
    /// indices in the batch (for the journal and the incremental fit).
    pub fn insert(&mut self, batch: &Batch) -> Vec<usize> {
        let setup = self.setup(&batch.setup);
        self.received += batch.points.len() as u64;
        let inv = 1.0 / self.voxel;
        let mut kept = Vec::new();
        for (k, p) in batch.points.iter().enumerate() {
            if !p.is_finite() {
                continue;
            }
            // Saturating casts: ±21 000 km at 1 cm, far beyond any survey.
            let key = (
                (p.x * inv).floor() as i32,
                (p.y * inv).floor() as i32,
                (p.z * inv).floor() as i32,
            );
            let shard = (key.0 ^ key.1.rotate_left(11) ^ key.2.rotate_left(22)) as usize % SHARDS;
            if !self.occupied[shard].insert(key) {
                continue;
            }
            if self.tail.points.len() == CHUNK {
                self.full.push(Arc::new(std::mem::take(&mut self.tail)));
            }
            self.tail.points.push(p.xyz());
            self.tail.setup_of.push(setup);
            self.len += 1;
            let e = &mut self.extent;
            *e = [e[0].min(p.x), e[1].min(p.y), e[2].max(p.x), e[3].max(p.y)];
            kept.push(k);
        }
        self.coverage
            .add(kept.iter().map(|&k| batch.points[k].xyz()));
        kept
    }

    /// Stored points from index `from` on.
    pub fn points_from(&self, from: usize) -> impl Iterator<Item = [f64; 3]> + '_ {
        let (c, i) = (from / CHUNK, from % CHUNK);
        let chunks = self.full.iter().map(|c| &**c).chain([&self.tail]);
        chunks
            .skip(c)
            .enumerate()
            .flat_map(move |(k, chunk)| chunk.points[if k == 0 { i } else { 0 }..].iter().copied())
    }

    pub fn freeze(&self) -> Frozen {
        Frozen {
            chunks: self.full.clone(),
            tail: self.tail.clone(),
            positions: self.positions.clone(),
        }
    }

    /// Bytes held per stored point, roughly (for the benchmark).
    pub fn bytes_per_point(&self) -> f64 {
        let slots: usize = self.occupied.iter().map(|s| s.capacity()).sum();
        let hash = slots * (std::mem::size_of::<(i32, i32, i32)>() + 1);
        let points = (self.full.len() + 1) * CHUNK * (std::mem::size_of::<[f64; 3]>() + 4);
        (hash + points) as f64 / self.len().max(1) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloud::{Point, Pose};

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
        assert_eq!(kept, vec![0]);
        let kept = store.insert(&batch(1, &[[0.0015, 0.0, 0.0], [0.5, 0.0, 0.0]]));
        assert_eq!(kept, vec![1]);
        assert_eq!((store.len(), store.received), (2, 4));
        assert_eq!(store.setups.len(), 2);
        assert_eq!(store.freeze().to_fit_input(0.05).setup_of, vec![0, 1]);
        assert_eq!(store.extent, [0.001, 0.0, 0.5, 0.0]);
    }

    #[test]
    fn negative_coordinates_have_their_own_voxels() {
        let mut store = Store::new(0.01);
        store.insert(&batch(0, &[[-0.001, 0.0, 0.0], [0.001, 0.0, 0.0]]));
        assert_eq!(store.len(), 2);
    }

    #[test]
    fn snapshots_and_suffixes_cross_chunk_boundaries() {
        let mut store = Store::new(0.01);
        let n = CHUNK * 2 + 10;
        let pts: Vec<[f64; 3]> = (0..n).map(|i| [i as f64 * 0.02, 0.0, 0.0]).collect();
        store.insert(&batch(0, &pts));
        let frozen = store.freeze();
        store.insert(&batch(0, &[[0.0, 5.0, 0.0]]));
        assert_eq!(frozen.len(), n);
        assert_eq!(
            frozen.to_fit_input(0.05).points,
            pts,
            "a snapshot does not move"
        );
        let from = CHUNK - 3;
        let rest: Vec<[f64; 3]> = store.points_from(from).collect();
        assert_eq!(rest.len(), n + 1 - from);
        assert_eq!(rest[0], pts[from]);
        assert_eq!(*rest.last().unwrap(), [0.0, 5.0, 0.0]);
    }
}
