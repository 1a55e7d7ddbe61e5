//! The point store: every point the fitting stage keeps, one per voxel, so
//! memory grows with the surface seen and not with minutes of scanning. It
//! still counts every point received. Points of all setups meet in the
//! project frame; each remembers its setup (for beams through windows).
//!
//! About 15 bytes per stored point: offsets from the store's origin (the
//! first batch's median) as
//! `f32` (within 0.03 mm at a kilometre, 0.25 mm at 4 km: far below the
//! voxel),
//! setups as runs (points come setup by setup), and the compact voxel set
//! of `voxels.rs`. Points live in fixed-size chunks shared by `Arc`, so a
//! refit's snapshot costs the fitting stage a list of pointers and a copy
//! of one partial chunk; the refit thread does the rest.

mod voxels;

use std::sync::Arc;

use rustc_hash::FxHashMap;

use super::coverage;
use crate::cloud::{Batch, Setup};
use crate::fit::FitInput;
use crate::fit::cells::floor_i32;
use voxels::Voxels;

const CHUNK: usize = 1 << 16;

/// Stored points as offsets from the store's origin.
type Chunk = Vec<[f32; 3]>;

/// Where the points of one setup begin: `(first index, setup)`.
type Run = (usize, u32);

pub struct Store {
    voxel: f64,
    occupied: Voxels,
    /// The whole metres of the first batch's median: offsets stay small.
    origin: [f64; 3],
    full: Vec<Arc<Chunk>>,
    tail: Chunk,
    runs: Vec<Run>,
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
    origin: [f64; 3],
    chunks: Vec<Arc<Chunk>>,
    tail: Chunk,
    runs: Vec<Run>,
    positions: Vec<[f64; 3]>,
}

fn restored(origin: &[f64; 3], p: &[f32; 3]) -> [f64; 3] {
    [
        origin[0] + f64::from(p[0]),
        origin[1] + f64::from(p[1]),
        origin[2] + f64::from(p[2]),
    ]
}

/// The whole metres of the median of `points` per axis: a stray return
/// among the first cannot put the origin, and with it every offset's
/// precision, kilometres away.
fn middle_of(points: &[crate::cloud::Point]) -> Option<[f64; 3]> {
    let finite: Vec<[f64; 3]> = points
        .iter()
        .filter(|p| p.is_finite())
        .map(|p| p.xyz())
        .collect();
    if finite.is_empty() {
        return None;
    }
    let mut middle = [0.0; 3];
    for (k, m) in middle.iter_mut().enumerate() {
        let mut v: Vec<f64> = finite.iter().map(|p| p[k]).collect();
        let half = v.len() / 2;
        *m = v.select_nth_unstable_by(half, f64::total_cmp).1.trunc();
    }
    Some(middle)
}

/// The setup of point `i`.
fn setup_at(runs: &[Run], i: usize) -> u32 {
    let k = runs.partition_point(|r| r.0 <= i);
    runs[k.saturating_sub(1)].1
}

impl Frozen {
    pub fn len(&self) -> usize {
        self.chunks.len() * CHUNK + self.tail.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The points in the form the fitting takes, in its plan-cell order
    /// (a copy: run it off the fitting stage's thread).
    pub fn to_fit_input(&self, cell: f64) -> FitInput {
        let point = |i: usize| {
            let p = match self.chunks.get(i / CHUNK) {
                Some(c) => &c[i % CHUNK],
                None => &self.tail[i - self.chunks.len() * CHUNK],
            };
            restored(&self.origin, p)
        };
        crate::fit::cells::gather_in_cell_order(
            self.len(),
            point,
            |i| setup_at(&self.runs, i),
            self.positions.clone(),
            cell,
        )
    }
}

impl Store {
    pub fn new(voxel: f64) -> Store {
        Store {
            voxel,
            occupied: Voxels::default(),
            origin: [0.0; 3],
            full: Vec::new(),
            tail: Chunk::new(),
            runs: Vec::new(),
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
        if self.runs.last().is_none_or(|r| r.1 != setup) {
            self.runs.push((self.len, setup));
        }
        if self.len == 0
            && let Some(origin) = middle_of(&batch.points)
        {
            self.origin = origin;
        }
        let inv = 1.0 / self.voxel;
        let mut kept = Vec::new();
        for (k, p) in batch.points.iter().enumerate() {
            if !p.is_finite() {
                continue;
            }
            // Saturating casts: ±21 000 km at 1 cm, far beyond any survey.
            let key = [
                floor_i32(p.x * inv),
                floor_i32(p.y * inv),
                floor_i32(p.z * inv),
            ];
            if !self.occupied.insert(key) {
                continue;
            }
            if self.tail.len() == CHUNK {
                self.full.push(Arc::new(std::mem::take(&mut self.tail)));
                self.tail.reserve_exact(CHUNK);
            }
            let o = &self.origin;
            self.tail.push([
                (p.x - o[0]) as f32,
                (p.y - o[1]) as f32,
                (p.z - o[2]) as f32,
            ]);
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
            .flat_map(move |(k, chunk)| chunk[if k == 0 { i } else { 0 }..].iter())
            .map(|p| restored(&self.origin, p))
    }

    pub fn freeze(&self) -> Frozen {
        Frozen {
            origin: self.origin,
            chunks: self.full.clone(),
            tail: self.tail.clone(),
            runs: self.runs.clone(),
            positions: self.positions.clone(),
        }
    }

    /// Bytes held per stored point, roughly (for the benchmark).
    pub fn bytes_per_point(&self) -> f64 {
        let points = (self.full.len() + 1) * CHUNK * std::mem::size_of::<[f32; 3]>();
        (self.occupied.bytes() + points) as f64 / self.len().max(1) as f64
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
        let pts: Vec<[f64; 3]> = (0..n).map(|i| [i as f64 * 0.011, 0.0, 0.0]).collect();
        store.insert(&batch(0, &pts));
        let frozen = store.freeze();
        store.insert(&batch(0, &[[0.0, 5.0, 0.0]]));
        assert_eq!(frozen.len(), n);
        let snapshot = frozen.to_fit_input(0.05).points;
        assert_eq!(snapshot.len(), n, "a snapshot does not move");
        assert!(snapshot.iter().zip(&pts).all(|(a, b)| near(*a, *b)));
        let from = CHUNK - 3;
        let rest: Vec<[f64; 3]> = store.points_from(from).collect();
        assert_eq!(rest.len(), n + 1 - from);
        assert!(near(rest[0], pts[from]));
        assert!(near(*rest.last().unwrap(), [0.0, 5.0, 0.0]));
    }

    /// Within a tenth of a millimetre.
    fn near(a: [f64; 3], b: [f64; 3]) -> bool {
        (0..3).all(|k| (a[k] - b[k]).abs() < 1e-4)
    }

    #[test]
    fn a_stray_first_return_does_not_cost_the_others_their_precision() {
        let mut store = Store::new(0.01);
        let good = [
            [512_345.678_9, 5_401_234.567_8, 312.345_6],
            [512_346.0, 5_401_235.0, 313.0],
        ];
        store.insert(&batch(0, &[[1e12, -1e12, 1e9], good[0], good[1]]));
        let input = store.freeze().to_fit_input(0.05);
        assert!(near(input.points[0], good[0]) && near(input.points[1], good[1]));
    }

    #[test]
    fn projected_coordinates_keep_a_tenth_of_a_millimetre_and_setups_their_runs() {
        let mut store = Store::new(0.01);
        // UTM-sized coordinates, a kilometre apart, setups 7, 8, then 7 again.
        let a = [512_345.678_9, 5_401_234.567_8, 312.345_6];
        let b = [a[0] + 1000.0, a[1] - 750.0, a[2] + 20.0];
        let c = [a[0] + 3.0, a[1], a[2]];
        store.insert(&batch(7, &[a]));
        store.insert(&batch(8, &[b]));
        store.insert(&batch(7, &[c]));
        let input = store.freeze().to_fit_input(0.05);
        assert_eq!(input.points.len(), 3);
        // In cell order: a, c, b.
        assert!(near(input.points[0], a) && near(input.points[1], c) && near(input.points[2], b));
        assert_eq!(input.setup_of, vec![0, 0, 1]);
    }
}
