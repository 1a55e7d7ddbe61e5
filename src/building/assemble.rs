//! How a building model becomes geometry, in the order its primitives
//! are numbered: each exterior edge story by story (windows and their
//! panes, doors, reveals, the facade and the inner face), then each
//! story's slabs, partitions and furniture, the roof, and what stands
//! around the building (ground, cars, trees, bushes).

use super::geometry::{
    Builder, FaceKind, Geometry, OpeningClass, SurfaceClass, WallFrame, add, dot2, inset, scale,
    unit,
};
use super::model::{Building, InteriorWall, Story, Window, WindowKind};
use super::openings::Rect2;
use crate::raycast::{Shape, hash_unit};

/// Foliage stops a beam with this probability per blob it crosses.
const CROWN_OPACITY: f64 = 0.55;
const BUSH_OPACITY: f64 = 0.7;
/// Blinds hang this far inside the room from the wall's inner face.
const BLINDS_OFFSET: f64 = 0.04;

impl Geometry {
    pub fn of(b: &Building) -> Geometry {
        let mut g = Builder::default();
        let inner = inset(&b.footprint, b.exterior_thickness);
        for e in 0..b.footprint.len() {
            g.exterior_edge(b, e, &inner);
        }
        for k in 0..b.stories.len() {
            g.story_inside(b, k, &inner);
        }
        let s = g.surface(SurfaceClass::Roof, None);
        let roof = Shape::Polygon {
            z: b.roof_top(),
            vertices: b.footprint.clone(),
        };
        g.push(roof, s, 1.0);
        g.surroundings(b);
        Geometry {
            primitives: g.primitives,
            surfaces: g.surfaces,
            faces: g.faces,
            openings: g.openings,
        }
    }
}

/// An exterior edge's wall: its frame on the outer face (normal inward),
/// its length and the span of its inner face.
struct Edge {
    frame: WallFrame,
    len: f64,
    u_inner: [f64; 2],
}

impl Builder {
    /// Exterior edge `e` (footprint corner `e` to the next), story by story.
    fn exterior_edge(&mut self, b: &Building, e: usize, inner: &[[f64; 2]]) {
        let n = b.footprint.len();
        let (a, next) = (b.footprint[e], b.footprint[(e + 1) % n]);
        let (dir, len) = unit(a, next);
        let frame = WallFrame {
            base: a,
            dir,
            normal: [-dir[1], dir[0]],
            thickness: b.exterior_thickness,
        };
        let u_inner = [
            dot2(add(inner[e], scale(a, -1.0)), dir),
            dot2(add(inner[(e + 1) % n], scale(a, -1.0)), dir),
        ];
        let edge = Edge {
            frame,
            len,
            u_inner,
        };
        for k in 0..b.stories.len() {
            self.exterior_story(b, e, k, &edge);
        }
    }

    /// Story `k` of an exterior edge: its openings, their reveals, and
    /// the facade and inner faces around them.
    fn exterior_story(&mut self, b: &Building, e: usize, k: usize, edge: &Edge) {
        let (frame, t, story) = (&edge.frame, b.exterior_thickness, &b.stories[k]);
        let mut holes = Vec::new();
        for w in b
            .windows
            .iter()
            .filter(|w| w.wall == e && w.stories.contains(&k))
        {
            holes.extend(self.window(b, w, k, frame));
        }
        for d in b.doors.iter().filter(|d| d.wall == e && d.story == k) {
            let hole = Rect2 {
                u: [d.from, d.to],
                z: [story.floor, story.floor + d.head],
            };
            self.opening(frame, hole, k, OpeningClass::Door, true, t, true);
            holes.push(hole);
        }
        let reveals: Vec<Shape> = holes
            .iter()
            .flat_map(|h| frame.reveals(*h, [0.0, t], story.floor))
            .collect();
        self.solid(reveals, SurfaceClass::Reveal);
        // The facade runs from this floor to the next (the slab edge
        // belongs to the story below), the first from the ground.
        let ground_z = b.ground.as_ref().map(|gr| gr.z);
        let z_lo = if k == 0 {
            story.floor.min(ground_z.unwrap_or(f64::INFINITY))
        } else {
            story.floor
        };
        let z_hi = b.stories.get(k + 1).map_or(b.roof_top(), |s| s.floor);
        let facade = Rect2 {
            u: [0.0, edge.len],
            z: [z_lo, z_hi],
        };
        let inward = frame.normal;
        let outward = scale(inward, -1.0);
        let (kind, class) = (FaceKind::Facade, SurfaceClass::Facade);
        self.wall_face(frame, 0.0, facade, &holes, k, kind, class, outward);
        let inside = Rect2 {
            u: edge.u_inner,
            z: [story.floor, story.ceiling],
        };
        let (kind, class) = (FaceKind::ExteriorInner, SurfaceClass::ExteriorInner);
        self.wall_face(frame, t, inside, &holes, k, kind, class, inward);
    }

    /// A window's holes in story `k` (one per repeat), each with its pane.
    fn window(&mut self, b: &Building, w: &Window, k: usize, frame: &WallFrame) -> Vec<Rect2> {
        let (t, story) = (b.exterior_thickness, &b.stories[k]);
        let copies = w.repeat.map_or(1, |r| r.count.max(1));
        (0..copies)
            .map(|c| {
                let shift = w.repeat.map_or(0.0, |r| r.spacing * c as f64);
                let hole = Rect2 {
                    u: [w.from + shift, w.to + shift],
                    z: [story.floor + w.sill, story.floor + w.head],
                };
                let transmits = w.kind != WindowKind::Opaque;
                self.opening(frame, hole, k, OpeningClass::Window, true, t, transmits);
                self.pane(b, w.kind, frame, hole);
                hole
            })
            .collect()
    }

    /// What fills a window's hole: glass that sometimes answers (with
    /// realism), blinds inside it, or an opaque panel.
    fn pane(&mut self, b: &Building, kind: WindowKind, frame: &WallFrame, hole: Rect2) {
        let t = b.exterior_thickness;
        match kind {
            WindowKind::Glass => {
                if let Some(r) = b.realism.filter(|r| r.glass_returns + r.ghosts > 0.0) {
                    let s = self.surface(SurfaceClass::Glass, None);
                    self.push(frame.face(hole, t / 2.0), s, r.glass_returns + r.ghosts);
                }
            }
            WindowKind::Blinds => {
                let s = self.surface(SurfaceClass::Blinds, None);
                self.push(frame.face(hole, t + BLINDS_OFFSET), s, 1.0);
            }
            WindowKind::Opaque => {
                let s = self.surface(SurfaceClass::Facade, None);
                self.push(frame.face(hole, t / 2.0), s, 1.0);
            }
        }
    }

    /// Story `k`'s ceiling and floor slabs, partitions and furniture.
    fn story_inside(&mut self, b: &Building, k: usize, inner: &[[f64; 2]]) {
        let story = &b.stories[k];
        for (z, class) in [
            (story.ceiling, SurfaceClass::Ceiling),
            (story.floor, SurfaceClass::Floor),
        ] {
            let s = self.surface(class, None);
            let slab = Shape::Polygon {
                z,
                vertices: inner.to_vec(),
            };
            self.push(slab, s, 1.0);
        }
        for w in b.interior_walls.iter().filter(|w| w.stories.contains(&k)) {
            self.partition(w, k, story);
        }
        for f in b.furniture.iter().filter(|f| f.story == k) {
            let shapes = boxed(f.center, f.heading, f.size, story.floor);
            self.solid(shapes, SurfaceClass::Clutter);
        }
    }

    /// A partition in story `k`: both faces around its doors, its ends
    /// and its doors' reveals.
    fn partition(&mut self, w: &InteriorWall, k: usize, story: &Story) {
        let (dir, len) = unit(w.start, w.end);
        let left = [-dir[1], dir[0]];
        let frame = WallFrame {
            base: add(w.start, scale(left, -w.thickness / 2.0)),
            dir,
            normal: left,
            thickness: w.thickness,
        };
        let z = [story.floor, story.ceiling];
        let holes: Vec<Rect2> = w
            .doors
            .iter()
            .map(|d| Rect2 {
                u: [d.from, d.to],
                z: [story.floor, (story.floor + d.head).min(story.ceiling)],
            })
            .collect();
        for hole in &holes {
            let door = OpeningClass::Door;
            self.opening(&frame, *hole, k, door, false, w.thickness, true);
        }
        let face = Rect2 { u: [0.0, len], z };
        let (kind, class) = (FaceKind::Interior, SurfaceClass::InteriorWall);
        self.wall_face(&frame, 0.0, face, &holes, k, kind, class, scale(left, -1.0));
        self.wall_face(&frame, w.thickness, face, &holes, k, kind, class, left);
        let ends = [
            frame.jamb(0.0, [0.0, w.thickness], z),
            frame.jamb(len, [0.0, w.thickness], z),
        ];
        self.solid(ends, SurfaceClass::InteriorWall);
        let reveals: Vec<Shape> = holes
            .iter()
            .flat_map(|h| frame.reveals(*h, [0.0, w.thickness], story.floor))
            .collect();
        self.solid(reveals, SurfaceClass::Reveal);
    }

    /// The ground around the footprint, cars, trees and bushes.
    fn surroundings(&mut self, b: &Building) {
        let outside_z = b.ground.as_ref().map_or(b.stories[0].floor, |g| g.z);
        if let Some(ground) = &b.ground {
            let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
            for p in &b.footprint {
                for i in 0..2 {
                    lo[i] = lo[i].min(p[i]);
                    hi[i] = hi[i].max(p[i]);
                }
            }
            let m = ground.margin;
            let shape = Shape::Rect {
                origin: [lo[0] - m, lo[1] - m, ground.z],
                u: [1.0, 0.0, 0.0],
                v: [0.0, 1.0, 0.0],
                size: [hi[0] - lo[0] + 2.0 * m, hi[1] - lo[1] + 2.0 * m],
            };
            self.solid([shape], SurfaceClass::Ground);
        }
        for c in &b.cars {
            let h = c.heading.to_radians();
            let back = [c.position[0] - 0.3 * h.cos(), c.position[1] - 0.3 * h.sin()];
            let shapes = [
                boxed(c.position, c.heading, [4.5, 1.8, 0.9], outside_z + 0.15),
                boxed(back, c.heading, [2.4, 1.6, 0.5], outside_z + 1.05),
            ];
            self.solid(shapes.into_iter().flatten(), SurfaceClass::Clutter);
        }
        for tree in &b.trees {
            let s = self.surface(SurfaceClass::Vegetation, None);
            let top = outside_z + tree.trunk_height + tree.crown_radius * 0.5;
            let trunk = Shape::Cylinder {
                center: tree.position,
                radius: tree.trunk_radius,
                z: [outside_z, top],
            };
            self.push(trunk, s, 1.0);
            let center = [
                tree.position[0],
                tree.position[1],
                outside_z + tree.trunk_height + tree.crown_radius * 0.8,
            ];
            for blob in blobs(center, tree.crown_radius, 24, [0.25, 0.45]) {
                self.push(blob, s, CROWN_OPACITY);
            }
        }
        for bush in &b.bushes {
            let s = self.surface(SurfaceClass::Vegetation, None);
            let center = [
                bush.position[0],
                bush.position[1],
                outside_z + bush.radius * 0.6,
            ];
            for blob in blobs(center, bush.radius, 10, [0.35, 0.55]) {
                self.push(blob, s, BUSH_OPACITY);
            }
        }
    }
}

/// Box with its base at `z0`: four sides and a top.
fn boxed(center: [f64; 2], heading_deg: f64, size: [f64; 3], z0: f64) -> Vec<Shape> {
    let h = heading_deg.to_radians();
    let dir = [h.cos(), h.sin()];
    let normal = [-dir[1], dir[0]];
    let frame = WallFrame {
        base: add(
            center,
            add(scale(dir, -size[0] / 2.0), scale(normal, -size[1] / 2.0)),
        ),
        dir,
        normal,
        thickness: size[1],
    };
    let z = [z0, z0 + size[2]];
    vec![
        frame.face(
            Rect2 {
                u: [0.0, size[0]],
                z,
            },
            0.0,
        ),
        frame.face(
            Rect2 {
                u: [0.0, size[0]],
                z,
            },
            size[1],
        ),
        frame.jamb(0.0, [0.0, size[1]], z),
        frame.jamb(size[0], [0.0, size[1]], z),
        frame.level([0.0, size[0]], [0.0, size[1]], z[1]),
    ]
}

/// Blobs of foliage scattered in a sphere, reproducible from the position.
fn blobs(center: [f64; 3], radius: f64, count: usize, size: [f64; 2]) -> Vec<Shape> {
    let key =
        (center[0] * 1000.0) as i64 as u64 ^ ((center[1] * 1000.0) as i64 as u64).rotate_left(32);
    (0..count as u64)
        .map(|k| {
            let r = |j: u64| hash_unit(key, k * 8 + j);
            // Uniform direction, radius biased outward: a crown is leafier at its skin.
            let (zc, phi) = (2.0 * r(0) - 1.0, std::f64::consts::TAU * r(1));
            let s = (1.0 - zc * zc).sqrt();
            let dist = radius * (0.3 + 0.6 * r(2).sqrt());
            Shape::Sphere {
                center: [
                    center[0] + dist * s * phi.cos(),
                    center[1] + dist * s * phi.sin(),
                    center[2] + dist * zc * 0.8,
                ],
                radius: radius * (size[0] + (size[1] - size[0]) * r(3)),
            }
        })
        .collect()
}
