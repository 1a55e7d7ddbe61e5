//! Simulated exterior scans with ground truth: scanner setups sweep a
//! building's geometry column by column, as a real terrestrial scanner does,
//! with range noise, outliers, a maximum range and registration error.
//! Every return is attributed to the surface it came from (or marked an
//! outlier), which is what the ground truth counts.
//!
//! Results depend only on the building, the seed and the step scale: each
//! column draws from its own random stream, so columns can be computed in
//! any order or in parallel and the output is the same.

mod preview;
mod scanner;
mod truth;

pub use preview::write_preview;
pub use scanner::{Label, Return, SimSetup};
pub use truth::{Truth, TruthOpeningSeen, TruthSetup, TruthStory, TruthWall};

use crate::building::{Building, Geometry, SurfaceInfo};
use crate::cloud::{Point, Scan, Setup, SetupPoints};
use crate::raycast::{Bvh, Ray};

pub struct Simulation {
    pub building: Building,
    pub geometry: Geometry,
    bvh: Bvh,
    pub seed: u64,
    /// Multiplies every setup's angular steps (larger is coarser).
    step_scale: f64,
}

/// One setup's sweep: `columns × rows` cells, column by column, each
/// column bottom to top; `None` is a missing return.
pub struct SetupSweep {
    pub setup: SimSetup,
    pub cells: Vec<Option<Return>>,
}

impl SetupSweep {
    pub fn returns(&self) -> impl Iterator<Item = &Return> {
        self.cells.iter().flatten()
    }
}

impl Simulation {
    pub fn new(building: Building, seed: u64) -> Simulation {
        let geometry = Geometry::of(&building);
        let bvh = Bvh::build(geometry.primitives.clone());
        Simulation {
            building,
            geometry,
            bvh,
            seed,
            step_scale: 1.0,
        }
    }

    pub fn step_scale(&self) -> f64 {
        self.step_scale
    }

    pub fn set_step_scale(&mut self, scale: f64) {
        self.step_scale = scale.max(1e-3);
    }

    /// Chooses the step scale so the scan holds about `points` returns: a
    /// pilot sweep at a coarse step tells how many rays come back.
    pub fn aim_for_points(&mut self, points: usize) {
        const PILOT: f64 = 8.0;
        let base = self.step_scale;
        self.step_scale = base * PILOT;
        let pilot: usize = self
            .setups()
            .iter()
            .map(|s| self.sweep(s).returns().count())
            .sum();
        let full_estimate = pilot as f64 * PILOT * PILOT;
        self.step_scale = base * (full_estimate / points.max(1) as f64).sqrt().max(1e-3);
    }

    pub fn setups(&self) -> Vec<SimSetup> {
        self.building
            .setups
            .iter()
            .enumerate()
            .map(|(i, s)| SimSetup::new(i, s, self.step_scale, self.seed))
            .collect()
    }

    /// The cells of one column, bottom to top.
    pub fn column(&self, setup: &SimSetup, column: usize) -> Vec<Option<Return>> {
        scanner::column(self, setup, column)
    }

    /// A whole setup, its columns computed on every core.
    pub fn sweep(&self, setup: &SimSetup) -> SetupSweep {
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
        let per = setup.columns.div_ceil(threads).max(1);
        let mut parts: Vec<Vec<Option<Return>>> = Vec::new();
        std::thread::scope(|scope| {
            let handles: Vec<_> = (0..setup.columns)
                .step_by(per)
                .map(|start| {
                    scope.spawn(move || {
                        let end = (start + per).min(setup.columns);
                        (start..end)
                            .flat_map(|c| self.column(setup, c))
                            .collect::<Vec<_>>()
                    })
                })
                .collect();
            for h in handles {
                // A panicking worker is a bug in the simulator itself.
                parts.push(h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)));
            }
        });
        SetupSweep {
            setup: setup.clone(),
            cells: parts.into_iter().flatten().collect(),
        }
    }

    pub fn run(&self) -> Vec<SetupSweep> {
        self.setups().iter().map(|s| self.sweep(s)).collect()
    }

    pub(crate) fn bvh(&self) -> &Bvh {
        &self.bvh
    }

    /// The first surface a noise-free beam from `origin` along `dir` (unit)
    /// meets, and its distance.
    pub fn cast(&self, origin: [f64; 3], dir: [f64; 3]) -> Option<(f64, SurfaceInfo)> {
        let ray = Ray { origin, dir, id: 0 };
        let hit = self.bvh.closest(&ray, 0.0, f64::INFINITY)?;
        Some((
            hit.t,
            self.geometry.surfaces[self.bvh.primitive(&hit).surface as usize],
        ))
    }
}

/// The returns as a scan: project-frame points through each setup's
/// recorded pose (which carries the registration error).
pub fn to_scan(sweeps: &[SetupSweep]) -> Scan {
    Scan {
        setups: sweeps
            .iter()
            .map(|s| SetupPoints {
                setup: Setup::new(s.setup.index as u32, s.setup.recorded_pose),
                points: s
                    .returns()
                    .map(|r| {
                        let [x, y, z] = s.setup.recorded_pose.apply(r.local);
                        Point {
                            x,
                            y,
                            z,
                            intensity: Some(r.intensity),
                            rgb: None,
                        }
                    })
                    .collect(),
            })
            .collect(),
    }
}
