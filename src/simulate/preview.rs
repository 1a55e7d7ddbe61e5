//! A top-down picture of a simulated scan: points coloured by surface
//! class, ground-truth wall faces drawn over them, setups marked.

use std::path::Path;

use image::{Rgb, RgbImage};

use super::{Label, SetupSweep, Simulation};
use crate::building::SurfaceClass;

const WIDTH: u32 = 1400;

fn colour(label: Label, sim: &Simulation) -> Rgb<u8> {
    let class = match label {
        Label::Outlier => return Rgb([255, 0, 255]),
        Label::Surface(s) => sim.geometry.surfaces[s as usize].class,
    };
    Rgb(match class {
        SurfaceClass::Facade => [150, 150, 150],
        SurfaceClass::ExteriorInner => [40, 110, 220],
        SurfaceClass::InteriorWall => [0, 160, 200],
        SurfaceClass::Ceiling => [240, 190, 60],
        SurfaceClass::Floor => [200, 120, 60],
        SurfaceClass::Reveal => [120, 60, 160],
        SurfaceClass::Roof => [90, 90, 90],
        SurfaceClass::Clutter => [220, 60, 60],
        SurfaceClass::Blinds => [200, 90, 140],
        SurfaceClass::Ground => [205, 200, 185],
        SurfaceClass::Vegetation => [60, 160, 60],
        SurfaceClass::Glass => [140, 220, 240],
    })
}

/// Draws a line blended half and half with what is below, so points on a
/// true wall stay visible under it.
fn line(img: &mut RgbImage, a: (f64, f64), b: (f64, f64), c: Rgb<u8>) {
    let steps = (a.0 - b.0).abs().max((a.1 - b.1).abs()).ceil().max(1.0) as usize;
    for i in 0..=steps {
        let t = i as f64 / steps as f64;
        let (x, y) = (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
        if x >= 0.0 && y >= 0.0 && (x as u32) < img.width() && (y as u32) < img.height() {
            let p = img.get_pixel_mut(x as u32, y as u32);
            for k in 0..3 {
                p.0[k] = ((u16::from(p.0[k]) + u16::from(c.0[k])) / 2) as u8;
            }
        }
    }
}

fn dot(img: &mut RgbImage, (x, y): (f64, f64), c: Rgb<u8>) {
    for (dx, dy) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)] {
        let (px, py) = (x + dx, y + dy);
        if px >= 0.0 && py >= 0.0 && (px as u32) < img.width() && (py as u32) < img.height() {
            img.put_pixel(px as u32, py as u32, c);
        }
    }
}

pub fn write_preview(
    sim: &Simulation,
    sweeps: &[SetupSweep],
    path: &Path,
) -> Result<(), image::ImageError> {
    // Frame the building and the scanners, with a margin.
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    let mut grow = |p: [f64; 2]| {
        for i in 0..2 {
            lo[i] = lo[i].min(p[i]);
            hi[i] = hi[i].max(p[i]);
        }
    };
    sim.building.footprint.iter().for_each(|p| grow(*p));
    sim.building
        .setups
        .iter()
        .for_each(|s| grow([s.position[0], s.position[1]]));
    let margin = 3.0;
    let (x0, y1) = (lo[0] - margin, hi[1] + margin);
    let scale = f64::from(WIDTH) / (hi[0] - lo[0] + 2.0 * margin);
    let height = ((hi[1] - lo[1] + 2.0 * margin) * scale).ceil().max(1.0) as u32;
    let to_px = |x: f64, y: f64| ((x - x0) * scale, (y1 - y) * scale);
    let mut img = RgbImage::from_pixel(WIDTH, height, Rgb([255, 255, 255]));
    // Horizontal surfaces first, so walls stay visible from above.
    let horizontal = |label: Label| {
        matches!(label, Label::Surface(s) if matches!(
            sim.geometry.surfaces[s as usize].class,
            SurfaceClass::Ceiling | SurfaceClass::Floor | SurfaceClass::Ground | SurfaceClass::Roof
        ))
    };
    for pass_horizontal in [true, false] {
        for sweep in sweeps {
            for r in sweep
                .returns()
                .filter(|r| horizontal(r.label) == pass_horizontal)
            {
                let [x, y, _] = sweep.setup.true_pose.apply(r.local);
                dot(&mut img, to_px(x, y), colour(r.label, sim));
            }
        }
    }
    for f in &sim.geometry.faces {
        line(
            &mut img,
            to_px(f.start[0], f.start[1]),
            to_px(f.end[0], f.end[1]),
            Rgb([0, 0, 0]),
        );
    }
    for s in &sim.building.setups {
        let (px, py) = to_px(s.position[0], s.position[1]);
        for dx in -3..=3 {
            for dy in -3..=3 {
                dot(
                    &mut img,
                    (px + f64::from(dx), py + f64::from(dy)),
                    Rgb([230, 0, 0]),
                );
            }
        }
    }
    img.save(path)
}
