//! The primitive shapes and their closed-form ray intersections.

use super::{Ray, cross, dot, sub};

#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// `origin + a·u + b·v` for `a` in 0..`size[0]`, `b` in 0..`size[1]`;
    /// `u` and `v` orthonormal.
    Rect {
        origin: [f64; 3],
        u: [f64; 3],
        v: [f64; 3],
        size: [f64; 2],
    },
    /// A simple polygon in the horizontal plane `z`.
    Polygon {
        z: f64,
        vertices: Vec<[f64; 2]>,
    },
    Sphere {
        center: [f64; 3],
        radius: f64,
    },
    /// A vertical cylinder's side.
    Cylinder {
        center: [f64; 2],
        radius: f64,
        z: [f64; 2],
    },
}

#[derive(Debug, Clone, PartialEq)]
pub struct Primitive {
    pub shape: Shape,
    /// Probability that a ray stops here (1 for solid surfaces).
    pub opacity: f64,
    /// What the caller attributes returns to.
    pub surface: u32,
}

/// Rays nearly parallel to a plane miss it.
const PARALLEL: f64 = 1e-12;

impl Shape {
    pub fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        match self {
            Shape::Rect { origin, u, v, size } => {
                let mut lo = *origin;
                let mut hi = *origin;
                for (a, b) in [(1.0, 0.0), (0.0, 1.0), (1.0, 1.0)] {
                    for i in 0..3 {
                        let c = origin[i] + a * size[0] * u[i] + b * size[1] * v[i];
                        lo[i] = lo[i].min(c);
                        hi[i] = hi[i].max(c);
                    }
                }
                (lo, hi)
            }
            Shape::Polygon { z, vertices } => {
                let mut lo = [f64::INFINITY, f64::INFINITY, *z];
                let mut hi = [f64::NEG_INFINITY, f64::NEG_INFINITY, *z];
                for p in vertices {
                    for i in 0..2 {
                        lo[i] = lo[i].min(p[i]);
                        hi[i] = hi[i].max(p[i]);
                    }
                }
                (lo, hi)
            }
            Shape::Sphere {
                center: c,
                radius: r,
            } => (
                [c[0] - r, c[1] - r, c[2] - r],
                [c[0] + r, c[1] + r, c[2] + r],
            ),
            Shape::Cylinder {
                center: c,
                radius: r,
                z,
            } => ([c[0] - r, c[1] - r, z[0]], [c[0] + r, c[1] + r, z[1]]),
        }
    }

    /// Distance to the first intersection in `(t_min, t_max)` and the
    /// cosine of incidence.
    pub fn intersect(&self, ray: &Ray, t_min: f64, t_max: f64) -> Option<(f64, f64)> {
        let (o, d) = (ray.origin, ray.dir);
        match self {
            Shape::Rect { origin, u, v, size } => {
                let n = cross(*u, *v);
                let denom = dot(d, n);
                if denom.abs() < PARALLEL {
                    return None;
                }
                let t = dot(sub(*origin, o), n) / denom;
                if t <= t_min || t >= t_max {
                    return None;
                }
                let p = [o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]];
                let rel = sub(p, *origin);
                let (a, b) = (dot(rel, *u), dot(rel, *v));
                (a >= 0.0 && a <= size[0] && b >= 0.0 && b <= size[1]).then_some((t, denom.abs()))
            }
            Shape::Polygon { z, vertices } => {
                if d[2].abs() < PARALLEL {
                    return None;
                }
                let t = (z - o[2]) / d[2];
                if t <= t_min || t >= t_max {
                    return None;
                }
                let p = [o[0] + t * d[0], o[1] + t * d[1]];
                point_in_polygon(p, vertices).then_some((t, d[2].abs()))
            }
            Shape::Sphere { center, radius } => {
                let oc = sub(o, *center);
                let b = dot(oc, d);
                let c = dot(oc, oc) - radius * radius;
                let disc = b * b - c;
                if disc < 0.0 {
                    return None;
                }
                let s = disc.sqrt();
                let t = [-b - s, -b + s]
                    .into_iter()
                    .find(|t| *t > t_min && *t < t_max)?;
                let p = [o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]];
                let n = sub(p, *center);
                Some((t, (dot(n, d) / radius).abs()))
            }
            Shape::Cylinder { center, radius, z } => {
                let (ox, oy) = (o[0] - center[0], o[1] - center[1]);
                let a = d[0] * d[0] + d[1] * d[1];
                if a < PARALLEL {
                    return None;
                }
                let b = ox * d[0] + oy * d[1];
                let c = ox * ox + oy * oy - radius * radius;
                let disc = b * b - a * c;
                if disc < 0.0 {
                    return None;
                }
                let s = disc.sqrt();
                for t in [(-b - s) / a, (-b + s) / a] {
                    let pz = o[2] + t * d[2];
                    if t > t_min && t < t_max && pz >= z[0] && pz <= z[1] {
                        let (nx, ny) = ((ox + t * d[0]) / radius, (oy + t * d[1]) / radius);
                        return Some((t, (nx * d[0] + ny * d[1]).abs()));
                    }
                }
                None
            }
        }
    }
}

/// Even-odd rule; points on an edge may go either way.
pub fn point_in_polygon(p: [f64; 2], poly: &[[f64; 2]]) -> bool {
    let mut inside = false;
    let mut j = poly.len().wrapping_sub(1);
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[j]);
        if (a[1] > p[1]) != (b[1] > p[1])
            && p[0] < (b[0] - a[0]) * (p[1] - a[1]) / (b[1] - a[1]) + a[0]
        {
            inside = !inside;
        }
        j = i;
    }
    inside
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ray(o: [f64; 3], d: [f64; 3]) -> Ray {
        let n = dot(d, d).sqrt();
        Ray {
            origin: o,
            dir: [d[0] / n, d[1] / n, d[2] / n],
            id: 0,
        }
    }

    #[test]
    fn rect_is_hit_inside_and_missed_outside() {
        let wall = Shape::Rect {
            origin: [5.0, 0.0, 0.0],
            u: [0.0, 1.0, 0.0],
            v: [0.0, 0.0, 1.0],
            size: [4.0, 3.0],
        };
        let (t, cos) = wall
            .intersect(&ray([0.0, 1.0, 1.0], [1.0, 0.0, 0.0]), 0.0, 100.0)
            .unwrap();
        assert!((t - 5.0).abs() < 1e-12 && (cos - 1.0).abs() < 1e-12);
        assert!(
            wall.intersect(&ray([0.0, 5.0, 1.0], [1.0, 0.0, 0.0]), 0.0, 100.0)
                .is_none()
        );
        assert!(
            wall.intersect(&ray([0.0, 1.0, 1.0], [1.0, 0.0, 0.0]), 0.0, 4.0)
                .is_none()
        );
    }

    #[test]
    fn polygon_sphere_and_cylinder_hits_are_closed_form() {
        let tri = Shape::Polygon {
            z: 3.0,
            vertices: vec![[0.0, 0.0], [4.0, 0.0], [0.0, 4.0]],
        };
        let (t, _) = tri
            .intersect(&ray([1.0, 1.0, 0.0], [0.0, 0.0, 1.0]), 0.0, 10.0)
            .unwrap();
        assert!((t - 3.0).abs() < 1e-12);
        assert!(
            tri.intersect(&ray([3.0, 3.0, 0.0], [0.0, 0.0, 1.0]), 0.0, 10.0)
                .is_none()
        );

        let ball = Shape::Sphere {
            center: [10.0, 0.0, 0.0],
            radius: 2.0,
        };
        let (t, cos) = ball
            .intersect(&ray([0.0, 0.0, 0.0], [1.0, 0.0, 0.0]), 0.0, 100.0)
            .unwrap();
        assert!((t - 8.0).abs() < 1e-12 && (cos - 1.0).abs() < 1e-12);

        let trunk = Shape::Cylinder {
            center: [0.0, 6.0],
            radius: 1.0,
            z: [0.0, 2.0],
        };
        let (t, _) = trunk
            .intersect(&ray([0.0, 0.0, 1.0], [0.0, 1.0, 0.0]), 0.0, 100.0)
            .unwrap();
        assert!((t - 5.0).abs() < 1e-12);
        assert!(
            trunk
                .intersect(&ray([0.0, 0.0, 3.0], [0.0, 1.0, 0.0]), 0.0, 100.0)
                .is_none()
        );
    }
}
