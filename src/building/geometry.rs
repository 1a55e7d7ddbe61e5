//! From a [`Building`] to what a laser can hit: primitives with a surface
//! class each, and the ground-truth wall faces (per story, with the side
//! they face) that fitting is scored against.

use super::model::{Building, WindowKind};
use super::openings::{Rect2, subtract};
use crate::raycast::{Primitive, Shape, hash_unit};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SurfaceClass {
    /// Outer faces of exterior walls, and opaque window panes.
    Facade,
    /// Room side of exterior walls.
    ExteriorInner,
    /// Faces and ends of interior walls.
    InteriorWall,
    Ceiling,
    Floor,
    /// Jambs, sills and heads of windows and doors.
    Reveal,
    Roof,
    /// Furniture, blinds, cars.
    Clutter,
    Ground,
    Vegetation,
    /// Window panes, only with realism (glass returns and mirror ghosts).
    Glass,
}

impl SurfaceClass {
    pub const ALL: [SurfaceClass; 11] = [
        SurfaceClass::Facade,
        SurfaceClass::ExteriorInner,
        SurfaceClass::InteriorWall,
        SurfaceClass::Ceiling,
        SurfaceClass::Floor,
        SurfaceClass::Reveal,
        SurfaceClass::Roof,
        SurfaceClass::Clutter,
        SurfaceClass::Ground,
        SurfaceClass::Vegetation,
        SurfaceClass::Glass,
    ];

    pub fn name(self) -> &'static str {
        match self {
            SurfaceClass::Facade => "facade",
            SurfaceClass::ExteriorInner => "exterior_inner",
            SurfaceClass::InteriorWall => "interior_wall",
            SurfaceClass::Ceiling => "ceiling",
            SurfaceClass::Floor => "floor",
            SurfaceClass::Reveal => "reveal",
            SurfaceClass::Roof => "roof",
            SurfaceClass::Clutter => "clutter",
            SurfaceClass::Ground => "ground",
            SurfaceClass::Vegetation => "vegetation",
            SurfaceClass::Glass => "glass",
        }
    }

    /// Typical reflectance, for simulated intensity.
    pub fn reflectance(self) -> f64 {
        match self {
            SurfaceClass::Facade => 0.45,
            SurfaceClass::ExteriorInner | SurfaceClass::InteriorWall => 0.7,
            SurfaceClass::Ceiling => 0.8,
            SurfaceClass::Floor => 0.35,
            SurfaceClass::Reveal => 0.5,
            SurfaceClass::Roof => 0.3,
            SurfaceClass::Clutter => 0.4,
            SurfaceClass::Ground => 0.25,
            SurfaceClass::Vegetation => 0.3,
            SurfaceClass::Glass => 0.08,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FaceKind {
    Facade,
    ExteriorInner,
    Interior,
}

/// One side of a wall on one story: a vertical rectangle seen from the
/// side its normal points to.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TruthFace {
    pub id: u32,
    pub story: usize,
    pub kind: FaceKind,
    pub start: [f64; 2],
    pub end: [f64; 2],
    pub z_min: f64,
    pub z_max: f64,
    /// Unit normal pointing to where the face is seen from.
    pub normal: [f64; 2],
}

/// A window or door: the hole through a wall, on the wall's first face
/// (the facade of an exterior wall), `thickness` deep.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TruthOpening {
    pub story: usize,
    pub kind: OpeningClass,
    /// An exterior wall's opening (false: an interior wall's door).
    pub exterior: bool,
    pub start: [f64; 2],
    pub end: [f64; 2],
    pub z_min: f64,
    pub z_max: f64,
    pub thickness: f64,
    /// Unit, horizontal, from `start`'s face into the wall.
    pub inward: [f64; 2],
    /// A beam can pass (glass windows and doors; opaque panes cannot).
    pub transmits: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OpeningClass {
    Window,
    Door,
}

/// What a primitive's returns are attributed to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceInfo {
    pub class: SurfaceClass,
    /// The truth face this surface is part of.
    pub face: Option<u32>,
}

pub struct Geometry {
    pub primitives: Vec<Primitive>,
    /// Indexed by `Primitive::surface`.
    pub surfaces: Vec<SurfaceInfo>,
    pub faces: Vec<TruthFace>,
    pub openings: Vec<TruthOpening>,
}

/// Foliage stops a beam with this probability per blob it crosses.
const CROWN_OPACITY: f64 = 0.55;
const BUSH_OPACITY: f64 = 0.7;
/// Blinds hang this far inside the room from the wall's inner face.
const BLINDS_OFFSET: f64 = 0.04;

fn add(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] + b[0], a[1] + b[1]]
}
fn scale(a: [f64; 2], s: f64) -> [f64; 2] {
    [a[0] * s, a[1] * s]
}
fn unit(a: [f64; 2], b: [f64; 2]) -> ([f64; 2], f64) {
    let d = [b[0] - a[0], b[1] - a[1]];
    let len = d[0].hypot(d[1]);
    ([d[0] / len, d[1] / len], len)
}
fn dot2(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

/// A vertical wall plane: points `base + u·dir + w·normal` at height z.
#[derive(Clone, Copy)]
struct WallFrame {
    base: [f64; 2],
    dir: [f64; 2],
    /// Unit horizontal normal along which `w` is measured.
    normal: [f64; 2],
}

impl WallFrame {
    fn at(&self, u: f64, w: f64) -> [f64; 2] {
        add(add(self.base, scale(self.dir, u)), scale(self.normal, w))
    }

    /// The face at depth `w` over `r`.
    fn face(&self, r: Rect2, w: f64) -> Shape {
        let p = self.at(r.u[0], w);
        Shape::Rect {
            origin: [p[0], p[1], r.z[0]],
            u: [self.dir[0], self.dir[1], 0.0],
            v: [0.0, 0.0, 1.0],
            size: [r.u[1] - r.u[0], r.z[1] - r.z[0]],
        }
    }

    /// A jamb: the plane `u` = const over depths `w` and heights `z`.
    fn jamb(&self, u: f64, w: [f64; 2], z: [f64; 2]) -> Shape {
        let p = self.at(u, w[0]);
        Shape::Rect {
            origin: [p[0], p[1], z[0]],
            u: [self.normal[0], self.normal[1], 0.0],
            v: [0.0, 0.0, 1.0],
            size: [w[1] - w[0], z[1] - z[0]],
        }
    }

    /// A sill or head: the plane `z` = const over `u` and depths `w`.
    fn level(&self, u: [f64; 2], w: [f64; 2], z: f64) -> Shape {
        let p = self.at(u[0], w[0]);
        Shape::Rect {
            origin: [p[0], p[1], z],
            u: [self.dir[0], self.dir[1], 0.0],
            v: [self.normal[0], self.normal[1], 0.0],
            size: [u[1] - u[0], w[1] - w[0]],
        }
    }

    /// Jambs and head (and sill when above `floor`) of an opening through
    /// depths `w`.
    fn reveals(&self, hole: Rect2, w: [f64; 2], floor: f64) -> Vec<Shape> {
        let mut out = vec![
            self.jamb(hole.u[0], w, hole.z),
            self.jamb(hole.u[1], w, hole.z),
            self.level(hole.u, w, hole.z[1]),
        ];
        if hole.z[0] > floor + 1e-9 {
            out.push(self.level(hole.u, w, hole.z[0]));
        }
        out
    }
}

struct Builder {
    primitives: Vec<Primitive>,
    surfaces: Vec<SurfaceInfo>,
    faces: Vec<TruthFace>,
    openings: Vec<TruthOpening>,
}

impl Builder {
    fn surface(&mut self, class: SurfaceClass, face: Option<u32>) -> u32 {
        self.surfaces.push(SurfaceInfo { class, face });
        (self.surfaces.len() - 1) as u32
    }

    fn push(&mut self, shape: Shape, surface: u32, opacity: f64) {
        self.primitives.push(Primitive {
            shape,
            opacity,
            surface,
        });
    }

    fn solid(&mut self, shapes: impl IntoIterator<Item = Shape>, class: SurfaceClass) {
        let s = self.surface(class, None);
        for shape in shapes {
            self.push(shape, s, 1.0);
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn truth_face(
        &mut self,
        frame: &WallFrame,
        w: f64,
        u: [f64; 2],
        z: [f64; 2],
        story: usize,
        kind: FaceKind,
        facing: [f64; 2],
    ) -> u32 {
        let id = self.faces.len() as u32;
        self.faces.push(TruthFace {
            id,
            story,
            kind,
            start: frame.at(u[0], w),
            end: frame.at(u[1], w),
            z_min: z[0],
            z_max: z[1],
            normal: facing,
        });
        id
    }

    #[allow(clippy::too_many_arguments)]
    fn opening(
        &mut self,
        frame: &WallFrame,
        hole: Rect2,
        story: usize,
        kind: OpeningClass,
        exterior: bool,
        thickness: f64,
        transmits: bool,
    ) {
        self.openings.push(TruthOpening {
            story,
            kind,
            exterior,
            start: frame.at(hole.u[0], 0.0),
            end: frame.at(hole.u[1], 0.0),
            z_min: hole.z[0],
            z_max: hole.z[1],
            thickness,
            inward: frame.normal,
            transmits,
        });
    }

    /// A truth face and its visible parts (the face minus `holes`).
    #[allow(clippy::too_many_arguments)]
    fn wall_face(
        &mut self,
        frame: &WallFrame,
        w: f64,
        face: Rect2,
        holes: &[Rect2],
        story: usize,
        kind: FaceKind,
        class: SurfaceClass,
        facing: [f64; 2],
    ) {
        let id = self.truth_face(frame, w, face.u, face.z, story, kind, facing);
        let s = self.surface(class, Some(id));
        for part in subtract(face, holes) {
            self.push(frame.face(part, w), s, 1.0);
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

/// The inner polygon: each edge moved inward by `t`, corners where
/// neighbouring offset lines meet.
pub(super) fn inset(poly: &[[f64; 2]], t: f64) -> Vec<[f64; 2]> {
    let n = poly.len();
    (0..n)
        .map(|i| {
            let (prev, cur, next) = (poly[(i + n - 1) % n], poly[i], poly[(i + 1) % n]);
            let (d0, _) = unit(prev, cur);
            let (d1, _) = unit(cur, next);
            let (in0, in1) = ([-d0[1], d0[0]], [-d1[1], d1[0]]);
            let p0 = add(prev, scale(in0, t));
            let p1 = add(cur, scale(in1, t));
            // p0 + a·d0 = p1 + b·d1
            let det = d0[0] * (-d1[1]) - d0[1] * (-d1[0]);
            if det.abs() < 1e-9 {
                return add(cur, scale(in1, t));
            }
            let rhs = [p1[0] - p0[0], p1[1] - p0[1]];
            let a = (rhs[0] * (-d1[1]) - rhs[1] * (-d1[0])) / det;
            add(p0, scale(d0, a))
        })
        .collect()
}

impl Geometry {
    pub fn of(b: &Building) -> Geometry {
        let mut g = Builder {
            primitives: Vec::new(),
            surfaces: Vec::new(),
            faces: Vec::new(),
            openings: Vec::new(),
        };
        let t = b.exterior_thickness;
        let ground_z = b.ground.as_ref().map(|gr| gr.z);
        let base_z = b.stories[0].floor.min(ground_z.unwrap_or(f64::INFINITY));
        let roof_top = b.roof_top();
        let n = b.footprint.len();
        let inner = inset(&b.footprint, t);

        for e in 0..n {
            let (a, bb) = (b.footprint[e], b.footprint[(e + 1) % n]);
            let (dir, len) = unit(a, bb);
            let inward = [-dir[1], dir[0]];
            let frame = WallFrame {
                base: a,
                dir,
                normal: inward,
            };
            let outward = scale(inward, -1.0);
            let u_inner = [
                dot2(add(inner[e], scale(a, -1.0)), dir),
                dot2(add(inner[(e + 1) % n], scale(a, -1.0)), dir),
            ];
            for (k, story) in b.stories.iter().enumerate() {
                let mut holes = Vec::new();
                for w in b
                    .windows
                    .iter()
                    .filter(|w| w.wall == e && w.stories.contains(&k))
                {
                    let copies = w.repeat.map_or(1, |r| r.count.max(1));
                    for c in 0..copies {
                        let shift = w.repeat.map_or(0.0, |r| r.spacing * c as f64);
                        let hole = Rect2 {
                            u: [w.from + shift, w.to + shift],
                            z: [story.floor + w.sill, story.floor + w.head],
                        };
                        let transmits = w.kind != WindowKind::Opaque;
                        g.opening(&frame, hole, k, OpeningClass::Window, true, t, transmits);
                        match w.kind {
                            WindowKind::Glass => {
                                // A pane that sometimes answers (realism).
                                if let Some(r) =
                                    b.realism.filter(|r| r.glass_returns + r.ghosts > 0.0)
                                {
                                    let s = g.surface(SurfaceClass::Glass, None);
                                    g.push(
                                        frame.face(hole, t / 2.0),
                                        s,
                                        r.glass_returns + r.ghosts,
                                    );
                                }
                            }
                            WindowKind::Blinds => {
                                let s = g.surface(SurfaceClass::Clutter, None);
                                g.push(frame.face(hole, t + BLINDS_OFFSET), s, 1.0);
                            }
                            WindowKind::Opaque => {
                                let s = g.surface(SurfaceClass::Facade, None);
                                g.push(frame.face(hole, t / 2.0), s, 1.0);
                            }
                        }
                        holes.push(hole);
                    }
                }
                for d in b.doors.iter().filter(|d| d.wall == e && d.story == k) {
                    let hole = Rect2 {
                        u: [d.from, d.to],
                        z: [story.floor, story.floor + d.head],
                    };
                    g.opening(&frame, hole, k, OpeningClass::Door, true, t, true);
                    holes.push(hole);
                }
                let reveals: Vec<Shape> = holes
                    .iter()
                    .flat_map(|h| frame.reveals(*h, [0.0, t], story.floor))
                    .collect();
                g.solid(reveals, SurfaceClass::Reveal);
                // The facade runs from this floor to the next (the slab edge
                // belongs to the story below), the first from the ground.
                let z_lo = if k == 0 { base_z } else { story.floor };
                let z_hi = b.stories.get(k + 1).map_or(roof_top, |s| s.floor);
                g.wall_face(
                    &frame,
                    0.0,
                    Rect2 {
                        u: [0.0, len],
                        z: [z_lo, z_hi],
                    },
                    &holes,
                    k,
                    FaceKind::Facade,
                    SurfaceClass::Facade,
                    outward,
                );
                g.wall_face(
                    &frame,
                    t,
                    Rect2 {
                        u: u_inner,
                        z: [story.floor, story.ceiling],
                    },
                    &holes,
                    k,
                    FaceKind::ExteriorInner,
                    SurfaceClass::ExteriorInner,
                    inward,
                );
            }
        }

        for (k, story) in b.stories.iter().enumerate() {
            let s = g.surface(SurfaceClass::Ceiling, None);
            g.push(
                Shape::Polygon {
                    z: story.ceiling,
                    vertices: inner.clone(),
                },
                s,
                1.0,
            );
            let s = g.surface(SurfaceClass::Floor, None);
            g.push(
                Shape::Polygon {
                    z: story.floor,
                    vertices: inner.clone(),
                },
                s,
                1.0,
            );
            for w in b.interior_walls.iter().filter(|w| w.stories.contains(&k)) {
                let (dir, len) = unit(w.start, w.end);
                let left = [-dir[1], dir[0]];
                let half = w.thickness / 2.0;
                let frame = WallFrame {
                    base: add(w.start, scale(left, -half)),
                    dir,
                    normal: left,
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
                    g.opening(
                        &frame,
                        *hole,
                        k,
                        OpeningClass::Door,
                        false,
                        w.thickness,
                        true,
                    );
                }
                let face = Rect2 { u: [0.0, len], z };
                g.wall_face(
                    &frame,
                    0.0,
                    face,
                    &holes,
                    k,
                    FaceKind::Interior,
                    SurfaceClass::InteriorWall,
                    scale(left, -1.0),
                );
                g.wall_face(
                    &frame,
                    w.thickness,
                    face,
                    &holes,
                    k,
                    FaceKind::Interior,
                    SurfaceClass::InteriorWall,
                    left,
                );
                let ends = [
                    frame.jamb(0.0, [0.0, w.thickness], z),
                    frame.jamb(len, [0.0, w.thickness], z),
                ];
                g.solid(ends, SurfaceClass::InteriorWall);
                let reveals: Vec<Shape> = holes
                    .iter()
                    .flat_map(|h| frame.reveals(*h, [0.0, w.thickness], story.floor))
                    .collect();
                g.solid(reveals, SurfaceClass::Reveal);
            }
            for f in b.furniture.iter().filter(|f| f.story == k) {
                g.solid(
                    boxed(f.center, f.heading, f.size, story.floor),
                    SurfaceClass::Clutter,
                );
            }
        }
        let s = g.surface(SurfaceClass::Roof, None);
        g.push(
            Shape::Polygon {
                z: roof_top,
                vertices: b.footprint.clone(),
            },
            s,
            1.0,
        );

        let outside_z = ground_z.unwrap_or(b.stories[0].floor);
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
            g.solid([shape], SurfaceClass::Ground);
        }
        for c in &b.cars {
            let h = c.heading.to_radians();
            let back = [c.position[0] - 0.3 * h.cos(), c.position[1] - 0.3 * h.sin()];
            let shapes = [
                boxed(c.position, c.heading, [4.5, 1.8, 0.9], outside_z + 0.15),
                boxed(back, c.heading, [2.4, 1.6, 0.5], outside_z + 1.05),
            ];
            g.solid(shapes.into_iter().flatten(), SurfaceClass::Clutter);
        }
        for tree in &b.trees {
            let s = g.surface(SurfaceClass::Vegetation, None);
            let top = outside_z + tree.trunk_height + tree.crown_radius * 0.5;
            g.push(
                Shape::Cylinder {
                    center: tree.position,
                    radius: tree.trunk_radius,
                    z: [outside_z, top],
                },
                s,
                1.0,
            );
            let center = [
                tree.position[0],
                tree.position[1],
                outside_z + tree.trunk_height + tree.crown_radius * 0.8,
            ];
            for blob in blobs(center, tree.crown_radius, 24, [0.25, 0.45]) {
                g.push(blob, s, CROWN_OPACITY);
            }
        }
        for bush in &b.bushes {
            let s = g.surface(SurfaceClass::Vegetation, None);
            let center = [
                bush.position[0],
                bush.position[1],
                outside_z + bush.radius * 0.6,
            ];
            for blob in blobs(center, bush.radius, 10, [0.35, 0.55]) {
                g.push(blob, s, BUSH_OPACITY);
            }
        }
        Geometry {
            primitives: g.primitives,
            surfaces: g.surfaces,
            faces: g.faces,
            openings: g.openings,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inset_square_moves_every_corner_inward() {
        let sq = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]];
        let inner = inset(&sq, 0.3);
        let want = [[0.3, 0.3], [9.7, 0.3], [9.7, 9.7], [0.3, 9.7]];
        for (p, q) in inner.iter().zip(want) {
            assert!(
                (p[0] - q[0]).abs() < 1e-12 && (p[1] - q[1]).abs() < 1e-12,
                "{p:?}"
            );
        }
    }
}
