//! The paper's floor plan (section 4): a bitmap over the cloud's x-y range
//! at gamma pixels per metre; a pixel is black when its point at the
//! story's ceiling height lies on a wall of that story (close to its
//! plane, within its extent; the story's walls are those whose height
//! range meets the ceiling). Beyond the paper, rooms are filled light grey
//! and labelled with their areas in mid grey: black stays the walls'.

use font8x8::UnicodeFonts;
use geo::Contains;
use image::{GrayImage, Luma};

use crate::fit::{Plan, PlanRoom};
use crate::rooms::shape::polygon;

const WALL: Luma<u8> = Luma([0]);
const ROOM: Luma<u8> = Luma([232]);
const LABEL: Luma<u8> = Luma([96]);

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
    let frame = Frame { x0, y1, gamma };
    for room in plan.rooms_of(story) {
        fill(&mut img, &frame, room);
    }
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
                let [x, y] = frame.centre(px, py);
                let r = [x - a[0], y - a[1]];
                let along = r[0] * d[0] + r[1] * d[1];
                let across = (r[0] * d[1] - r[1] * d[0]).abs();
                if across <= near && (0.0..=len).contains(&along) {
                    img.put_pixel(px, py, WALL);
                }
            }
        }
    }
    for room in plan.rooms_of(story) {
        label(&mut img, &frame, room);
    }
    img
}

/// Pixel (column, row) to the project frame and back.
struct Frame {
    x0: f64,
    y1: f64,
    gamma: f64,
}

impl Frame {
    fn centre(&self, px: u32, py: u32) -> [f64; 2] {
        [
            self.x0 + (f64::from(px) + 0.5) / self.gamma,
            self.y1 - (f64::from(py) + 0.5) / self.gamma,
        ]
    }

    fn pixel(&self, p: [f64; 2]) -> [f64; 2] {
        [(p[0] - self.x0) * self.gamma, (self.y1 - p[1]) * self.gamma]
    }
}

fn fill(img: &mut GrayImage, frame: &Frame, room: &PlanRoom) {
    let shape = polygon(&room.polygon);
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in &room.polygon {
        let q = frame.pixel(*p);
        for k in 0..2 {
            lo[k] = lo[k].min(q[k]);
            hi[k] = hi[k].max(q[k]);
        }
    }
    let cols = lo[0].floor().max(0.0) as u32..hi[0].ceil().min(f64::from(img.width())) as u32;
    let rows = lo[1].floor().max(0.0) as u32..hi[1].ceil().min(f64::from(img.height())) as u32;
    for py in rows {
        for px in cols.clone() {
            let [x, y] = frame.centre(px, py);
            if shape.contains(&geo::Point::new(x, y)) {
                img.put_pixel(px, py, ROOM);
            }
        }
    }
}

/// The room's area in an 8 by 8 pixel font ("m2": a superscript does not
/// read at that size), centred on its label point, never over a wall's
/// pixel.
fn label(img: &mut GrayImage, frame: &Frame, room: &PlanRoom) {
    let text = format!("{:.1} m2", room.area);
    let glyphs: Vec<[u8; 8]> = text
        .chars()
        .filter_map(|c| font8x8::BASIC_FONTS.get(c))
        .collect();
    let [cx, cy] = frame.pixel(room.label_point());
    let left = cx - 4.0 * glyphs.len() as f64;
    let top = cy - 4.0;
    for (k, rows) in glyphs.iter().enumerate() {
        for (dy, bits) in rows.iter().enumerate() {
            for dx in 0..8 {
                if bits & (1 << dx) == 0 {
                    continue;
                }
                let (px, py) = (left + (8 * k + dx) as f64, top + dy as f64);
                if px < 0.0 || py < 0.0 {
                    continue;
                }
                let (px, py) = (px as u32, py as u32);
                if px < img.width() && py < img.height() && img.get_pixel(px, py) != &WALL {
                    img.put_pixel(px, py, LABEL);
                }
            }
        }
    }
}
