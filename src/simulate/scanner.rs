//! One scanner setup: its angular grid, its poses (true and as recorded),
//! and the cells of a column: ray cast, range noise, outliers, intensity.

use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal, StandardNormal};
use rand_pcg::Pcg64Mcg;

use super::Simulation;
use crate::building::SurfaceClass;
use crate::building::model::ScannerSetup;
use crate::cloud::Pose;
use crate::raycast::{Ray, Shape};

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

/// What a cell's random draws decide beyond the clean scan.
struct RealDraws {
    mix: f64,
    mix_at: f64,
    phi: f64,
    ghost: f64,
}

pub fn column(sim: &Simulation, setup: &SimSetup, column: usize) -> Vec<Option<Return>> {
    let cfg = &setup.config;
    let stream = mix(mix(sim.seed, setup.index as u64), column as u64);
    let mut rng = Pcg64Mcg::seed_from_u64(stream);
    let realism = sim.building.realism;
    let origin = cfg.position;
    (0..setup.rows)
        .map(|row| {
            // Every cell draws the same amount, so one cell's fate never
            // shifts another's.
            let (u_outlier, u_range, z, u_int): (f64, f64, f64, f64) = (
                rng.random(),
                rng.random(),
                StandardNormal.sample(&mut rng),
                rng.random(),
            );
            let draws = realism.map(|_| RealDraws {
                mix: rng.random(),
                mix_at: rng.random(),
                phi: rng.random(),
                ghost: rng.random(),
            });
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
            let (true_range, label, sigma) = match (realism, &draws) {
                (Some(r), Some(dr)) => realistic(sim, cfg, &ray, &hit, &r, dr)?,
                _ => (hit.t, Label::Surface(surface), cfg.noise.max(0.0)),
            };
            let (range, label) = if u_outlier < cfg.outliers {
                (
                    cfg.min_range + u_range * (true_range - cfg.min_range),
                    Label::Outlier,
                )
            } else {
                (true_range + sigma * z, label)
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

fn along(ray: &Ray, t: f64) -> [f64; 3] {
    [
        ray.origin[0] + t * ray.dir[0],
        ray.origin[1] + t * ray.dir[1],
        ray.origin[2] + t * ray.dir[2],
    ]
}

fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    v.map(|c| c / n)
}

/// The range a real scanner reports for `hit`, what it belongs to, and
/// its noise sigma (see [`crate::building::Realism`]). `None`: no return.
fn realistic(
    sim: &Simulation,
    cfg: &crate::building::model::ScannerSetup,
    ray: &Ray,
    hit: &crate::raycast::Hit,
    r: &crate::building::Realism,
    draws: &RealDraws,
) -> Option<(f64, Label, f64)> {
    let prim = sim.bvh().primitive(hit);
    let info = sim.geometry.surfaces[prim.surface as usize];
    let sigma = r.sigma(cfg.noise.max(0.0), hit.t, hit.cos_incidence);
    if info.class == SurfaceClass::Glass {
        // Of the beams the pane answers, this share is mirrored.
        if draws.ghost >= r.ghosts / (r.glass_returns + r.ghosts) {
            return Some((hit.t, Label::Surface(prim.surface), sigma));
        }
        let t = mirrored(sim, cfg, ray, hit, &prim.shape)?;
        return Some((t, Label::Outlier, sigma));
    }
    let mut t = hit.t;
    if let Some(f) = info.face {
        t -= off_plane(sim, r, ray, hit, f) / hit.cos_incidence.max(0.1);
    }
    // A mixed pixel: the beam's edge meets something else.
    let mixed = r.mixed_pixels > 0.0 && r.beam_divergence > 0.0 && draws.mix < r.mixed_pixels;
    if mixed
        && let Some(other) = beam_edge(sim, cfg, ray, r.beam_divergence, draws.phi)
        && (other - hit.t).abs() > 0.05
    {
        return Some((t + draws.mix_at * (other - hit.t), Label::Outlier, sigma));
    }
    Some((t, Label::Surface(prim.surface), sigma))
}

/// The range of a ghost: the beam mirrored by the pane `shape` at `hit`
/// to what it meets behind the scanner's back, the two legs summed.
fn mirrored(
    sim: &Simulation,
    cfg: &crate::building::model::ScannerSetup,
    ray: &Ray,
    hit: &crate::raycast::Hit,
    shape: &Shape,
) -> Option<f64> {
    let Shape::Rect { u, v, .. } = *shape else {
        return None;
    };
    let n = unit([
        u[1] * v[2] - u[2] * v[1],
        u[2] * v[0] - u[0] * v[2],
        u[0] * v[1] - u[1] * v[0],
    ]);
    let dn = ray.dir[0] * n[0] + ray.dir[1] * n[1] + ray.dir[2] * n[2];
    let mirrored = Ray {
        origin: along(ray, hit.t),
        dir: std::array::from_fn(|i| ray.dir[i] - 2.0 * dn * n[i]),
        id: ray.id ^ 0x6a09_e667_f3bc_c909,
    };
    let back = sim.bvh().closest(&mirrored, 0.01, cfg.max_range - hit.t)?;
    Some(hit.t + back.t)
}

/// How far face `f` stands off its plane where `ray` meets it at `hit`
/// (a bow, a lean): the beam meets it earlier or later.
fn off_plane(
    sim: &Simulation,
    r: &crate::building::Realism,
    ray: &Ray,
    hit: &crate::raycast::Hit,
    f: u32,
) -> f64 {
    let face = &sim.geometry.faces[f as usize];
    let p = along(ray, hit.t);
    let (dx, dy) = (face.end[0] - face.start[0], face.end[1] - face.start[1]);
    let s = ((p[0] - face.start[0]) * dx + (p[1] - face.start[1]) * dy) / (dx * dx + dy * dy);
    let h = crate::raycast::hash_unit(u64::from(f), 0xb0);
    let sign = [
        if h < 0.5 { 1.0 } else { -1.0 },
        if (h * 4.0) % 1.0 < 0.5 { 1.0 } else { -1.0 },
    ];
    r.deflection(s.clamp(0.0, 1.0), p[2] - face.z_min, sign)
}

/// The range the beam's edge meets, a `divergence` away from `ray` at the
/// angle `phi` (a turn's share) round it: a mixed pixel lies between.
fn beam_edge(
    sim: &Simulation,
    cfg: &crate::building::model::ScannerSetup,
    ray: &Ray,
    divergence: f64,
    phi: f64,
) -> Option<f64> {
    let d = ray.dir;
    let a = if d[2].abs() < 0.9 {
        [0.0, 0.0, 1.0]
    } else {
        [1.0, 0.0, 0.0]
    };
    let e1 = unit([
        d[1] * a[2] - d[2] * a[1],
        d[2] * a[0] - d[0] * a[2],
        d[0] * a[1] - d[1] * a[0],
    ]);
    let e2 = [
        d[1] * e1[2] - d[2] * e1[1],
        d[2] * e1[0] - d[0] * e1[2],
        d[0] * e1[1] - d[1] * e1[0],
    ];
    let (s, c) = (std::f64::consts::TAU * phi).sin_cos();
    let edge = Ray {
        dir: unit(std::array::from_fn(|i| {
            d[i] + divergence * (c * e1[i] + s * e2[i])
        })),
        ..*ray
    };
    Some(sim.bvh().closest(&edge, cfg.min_range, cfg.max_range)?.t)
}
