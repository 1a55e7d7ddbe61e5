//! From a [`Building`] to what a laser can hit: primitives with a surface
//! class each, and the ground-truth wall faces (per story, with the side
//! they face) that fitting is scored against.

use super::openings::{Rect2, subtract};
use crate::raycast::{Primitive, Shape};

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
    /// Furniture, cars.
    Clutter,
    /// Blinds drawn in a window: they show the window covered, not the
    /// room behind it.
    Blinds,
    Ground,
    Vegetation,
    /// Window panes, only with realism (glass returns and mirror ghosts).
    Glass,
}

impl SurfaceClass {
    pub const ALL: [SurfaceClass; 12] = [
        SurfaceClass::Facade,
        SurfaceClass::ExteriorInner,
        SurfaceClass::InteriorWall,
        SurfaceClass::Ceiling,
        SurfaceClass::Floor,
        SurfaceClass::Reveal,
        SurfaceClass::Roof,
        SurfaceClass::Clutter,
        SurfaceClass::Blinds,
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
            SurfaceClass::Blinds => "blinds",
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
            SurfaceClass::Clutter | SurfaceClass::Blinds => 0.4,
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
    /// The wall's thickness, face to face, metres (absent in truth files
    /// written before it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thickness: Option<f64>,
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

pub(super) fn add(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] + b[0], a[1] + b[1]]
}
pub(super) fn scale(a: [f64; 2], s: f64) -> [f64; 2] {
    [a[0] * s, a[1] * s]
}
pub(super) fn unit(a: [f64; 2], b: [f64; 2]) -> ([f64; 2], f64) {
    let d = [b[0] - a[0], b[1] - a[1]];
    let len = d[0].hypot(d[1]);
    ([d[0] / len, d[1] / len], len)
}
pub(super) fn dot2(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

/// A vertical wall plane: points `base + u·dir + w·normal` at height z.
#[derive(Clone, Copy)]
pub(super) struct WallFrame {
    pub base: [f64; 2],
    pub dir: [f64; 2],
    /// Unit horizontal normal along which `w` is measured.
    pub normal: [f64; 2],
    /// How deep the wall is along `normal`, face to face.
    pub thickness: f64,
}

impl WallFrame {
    pub(super) fn at(&self, u: f64, w: f64) -> [f64; 2] {
        add(add(self.base, scale(self.dir, u)), scale(self.normal, w))
    }

    /// The face at depth `w` over `r`.
    pub(super) fn face(&self, r: Rect2, w: f64) -> Shape {
        let p = self.at(r.u[0], w);
        Shape::Rect {
            origin: [p[0], p[1], r.z[0]],
            u: [self.dir[0], self.dir[1], 0.0],
            v: [0.0, 0.0, 1.0],
            size: [r.u[1] - r.u[0], r.z[1] - r.z[0]],
        }
    }

    /// A jamb: the plane `u` = const over depths `w` and heights `z`.
    pub(super) fn jamb(&self, u: f64, w: [f64; 2], z: [f64; 2]) -> Shape {
        let p = self.at(u, w[0]);
        Shape::Rect {
            origin: [p[0], p[1], z[0]],
            u: [self.normal[0], self.normal[1], 0.0],
            v: [0.0, 0.0, 1.0],
            size: [w[1] - w[0], z[1] - z[0]],
        }
    }

    /// A sill or head: the plane `z` = const over `u` and depths `w`.
    pub(super) fn level(&self, u: [f64; 2], w: [f64; 2], z: f64) -> Shape {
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
    pub(super) fn reveals(&self, hole: Rect2, w: [f64; 2], floor: f64) -> Vec<Shape> {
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

/// Primitives, surfaces and truth as they are added, in that order.
#[derive(Default)]
pub(super) struct Builder {
    pub primitives: Vec<Primitive>,
    pub surfaces: Vec<SurfaceInfo>,
    pub faces: Vec<TruthFace>,
    pub openings: Vec<TruthOpening>,
}

impl Builder {
    pub(super) fn surface(&mut self, class: SurfaceClass, face: Option<u32>) -> u32 {
        self.surfaces.push(SurfaceInfo { class, face });
        (self.surfaces.len() - 1) as u32
    }

    pub(super) fn push(&mut self, shape: Shape, surface: u32, opacity: f64) {
        self.primitives.push(Primitive {
            shape,
            opacity,
            surface,
        });
    }

    pub(super) fn solid(&mut self, shapes: impl IntoIterator<Item = Shape>, class: SurfaceClass) {
        let s = self.surface(class, None);
        for shape in shapes {
            self.push(shape, s, 1.0);
        }
    }

    #[allow(clippy::too_many_arguments)]
    pub(super) fn truth_face(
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
            thickness: Some(frame.thickness),
        });
        id
    }

    #[allow(clippy::too_many_arguments)]
    pub(super) fn opening(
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
    pub(super) fn wall_face(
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
