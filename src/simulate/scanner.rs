//! One scanner setup: its angular grid, its poses (true and as recorded),
//! and the cells of a column: ray cast, range noise, outliers, intensity.

use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};
use rand_pcg::Pcg64Mcg;

use super::Simulation;
use crate::building::model::ScannerSetup;
use crate::cloud::Pose;
use crate::raycast::Ray;

/// What a return is attributed to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Label {
    /// Index into the geometry's surfaces.
    Surface(u32),
    /// A spurious range (dust, multipath): belongs to no surface.
    Outlier,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Return {
    /// Scanner frame, metres.
    pub local: [f64; 3],
    /// Slope distance, metres.
    pub range: f64,
    pub intensity: f32,
    pub label: Label,
}

#[derive(Debug, Clone)]
pub struct SimSetup {
    pub index: usize,
    pub config: ScannerSetup,
    /// Where the scanner really stood: rays are cast from here.
    pub true_pose: Pose,
    /// What the registration says: points are reported through this.
    pub recorded_pose: Pose,
    pub columns: usize,
    pub rows: usize,
    /// Degrees: first azimuth (relative to the heading) and elevation, and steps.
    pub az0: f64,
    pub el0: f64,
    pub az_step: f64,
    pub el_step: f64,
}

fn mix(a: u64, b: u64) -> u64 {
    let mut z = a ^ b
        .wrapping_add(0x9e37_79b9_7f4a_7c15)
        .wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

impl SimSetup {
    pub fn new(index: usize, config: &ScannerSetup, step_scale: f64, seed: u64) -> SimSetup {
        let az_step = config.h_step * step_scale;
        let el_step = config.v_step * step_scale;
        let columns = ((config.h_fov[1] - config.h_fov[0]) / az_step).floor() as usize + 1;
        let rows = ((config.v_fov[1] - config.v_fov[0]) / el_step).floor() as usize + 1;
        let true_pose = Pose::from_heading(config.heading.to_radians(), config.position);
        let err = config.registration_error;
        let mut rng = Pcg64Mcg::seed_from_u64(mix(seed, 0x5e7u64 << 32 | index as u64));
        let mut gauss = |sigma: f64| match Normal::new(0.0, sigma) {
            Ok(n) if sigma > 0.0 => n.sample(&mut rng),
            _ => 0.0,
        };
        let dt = [
            gauss(err.translation),
            gauss(err.translation),
            gauss(err.translation),
        ];
        let dh = gauss(err.heading);
        let p = config.position;
        let recorded_pose = Pose::from_heading(
            (config.heading + dh).to_radians(),
            [p[0] + dt[0], p[1] + dt[1], p[2] + dt[2]],
        );
        SimSetup {
            index,
            config: config.clone(),
            true_pose,
            recorded_pose,
            columns,
            rows,
            az0: config.h_fov[0],
            el0: config.v_fov[0],
            az_step,
            el_step,
        }
    }

    /// Unit direction of a cell in the scanner frame.
    pub fn direction(&self, column: usize, row: usize) -> [f64; 3] {
        let az = (self.az0 + column as f64 * self.az_step).to_radians();
        let el = (self.el0 + row as f64 * self.el_step).to_radians();
        [el.cos() * az.cos(), el.cos() * az.sin(), el.sin()]
    }

    pub fn cells(&self) -> usize {
        self.columns * self.rows
    }
}

pub fn column(sim: &Simulation, setup: &SimSetup, column: usize) -> Vec<Option<Return>> {
    let cfg = &setup.config;
    let stream = mix(mix(sim.seed, setup.index as u64), column as u64);
    let mut rng = Pcg64Mcg::seed_from_u64(stream);
    let noise = Normal::new(0.0, cfg.noise.max(0.0)).ok();
    let origin = cfg.position;
    (0..setup.rows)
        .map(|row| {
            // Every cell draws the same amount, so one cell's fate never
            // shifts another's.
            let (u_outlier, u_range, n, u_int): (f64, f64, f64, f64) = (
                rng.random(),
                rng.random(),
                noise.map_or(0.0, |d| d.sample(&mut rng)),
                rng.random(),
            );
            let local_dir = setup.direction(column, row);
            let d = setup.true_pose.rotation * nalgebra::Vector3::from(local_dir);
            let dir = [d.x, d.y, d.z];
            let ray = Ray {
                origin,
                dir,
                id: stream ^ (row as u64).wrapping_mul(0x2545_f491_4f6c_dd1d),
            };
            let hit = sim.bvh().closest(&ray, cfg.min_range, cfg.max_range)?;
            let surface = sim.bvh().primitive(&hit).surface;
            let (range, label) = if u_outlier < cfg.outliers {
                (
                    cfg.min_range + u_range * (hit.t - cfg.min_range),
                    Label::Outlier,
                )
            } else {
                (hit.t + n, Label::Surface(surface))
            };
            let class = sim.geometry.surfaces[surface as usize].class;
            let intensity =
                class.reflectance() * (0.35 + 0.65 * hit.cos_incidence) * (-range / 250.0).exp()
                    + 0.02 * (u_int - 0.5);
            Some(Return {
                local: local_dir.map(|c| c * range),
                range,
                intensity: intensity.clamp(0.0, 1.0) as f32,
                label,
            })
        })
        .collect()
}
