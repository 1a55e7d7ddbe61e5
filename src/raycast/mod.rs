//! Exact ray casting against the simulator's surfaces: planar rectangles,
//! horizontal polygons, spheres and vertical cylinders, behind a bounding
//! volume hierarchy. Closest opaque hit wins; surfaces with opacity below
//! one (foliage) let a ray through with that probability, decided by a hash
//! of the ray and the primitive so results never depend on visiting order.

mod bvh;
mod primitive;

pub use bvh::Bvh;
pub use primitive::{Primitive, Shape, point_in_polygon};

/// A ray with unit direction; `id` makes partial transparency reproducible.
#[derive(Debug, Clone, Copy)]
pub struct Ray {
    pub origin: [f64; 3],
    pub dir: [f64; 3],
    pub id: u64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Distance along the ray.
    pub t: f64,
    /// Index of the primitive hit.
    pub primitive: u32,
    /// Cosine between the ray and the surface normal (0..1).
    pub cos_incidence: f64,
}

pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub(crate) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// A uniform number in 0..1 from two keys (SplitMix64 finaliser).
pub fn hash_unit(a: u64, b: u64) -> f64 {
    let mut z = a ^ b.wrapping_mul(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}
