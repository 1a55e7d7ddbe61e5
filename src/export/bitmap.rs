//! The paper's floor plan (section 4): a bitmap over the cloud's x-y range
//! at gamma pixels per metre; a pixel is black when its point at the
//! story's ceiling height lies on a wall of that story (close to its
//! plane, within its extent; the story's walls are those whose height
//! range meets the ceiling).

use image::{GrayImage, Luma};

use crate::fit::Plan;

/// Pixels per metre when the plan does not say (the paper's gamma).
const DEFAULT_GAMMA: f64 = 20.0;
/// Bitmaps are capped so a stray far point cannot ask for gigapixels.
const MAX_SIDE: f64 = 8000.0;

pub fn story_bitmap(plan: &Plan, story: usize) -> GrayImage {
    let gamma = plan
        .parameters
        .get("gamma")
        .and_then(|g| g.as_f64())
        .unwrap_or(DEFAULT_GAMMA);
    let [x0, y0, x1, y1] = plan.extent;
    let gamma = gamma.min(MAX_SIDE / (x1 - x0).max(y1 - y0).max(1e-9));
    let (w, h) = (
        ((x1 - x0) * gamma).ceil().max(1.0) as u32,
        ((y1 - y0) * gamma).ceil().max(1.0) as u32,
    );
    let mut img = GrayImage::from_pixel(w, h, Luma([255]));
    // "A very small distance": half a pixel's diagonal.
    let near = 0.75 / gamma;
    for wall in plan.walls_of(story) {
        let (a, b) = (wall.start, wall.end);
        let len = (b[0] - a[0]).hypot(b[1] - a[1]).max(1e-9);
        let d = [(b[0] - a[0]) / len, (b[1] - a[1]) / len];
        // Only pixels around the wall need testing.
        let (px0, px1) = (
            (a[0].min(b[0]) - near - x0) * gamma,
            (a[0].max(b[0]) + near - x0) * gamma,
        );
        let (py0, py1) = (
            (y1 - a[1].max(b[1]) - near) * gamma,
            (y1 - a[1].min(b[1]) + near) * gamma,
        );
        for py in (py0.floor().max(0.0) as u32)..(py1.ceil().min(f64::from(h)) as u32) {
            for px in (px0.floor().max(0.0) as u32)..(px1.ceil().min(f64::from(w)) as u32) {
                let (x, y) = (
                    x0 + (f64::from(px) + 0.5) / gamma,
                    y1 - (f64::from(py) + 0.5) / gamma,
                );
                let r = [x - a[0], y - a[1]];
                let along = r[0] * d[0] + r[1] * d[1];
                let across = (r[0] * d[1] - r[1] * d[0]).abs();
                if across <= near && (0.0..=len).contains(&along) {
                    img.put_pixel(px, py, Luma([0]));
                }
            }
        }
    }
    img
}
