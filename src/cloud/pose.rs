//! Rigid poses: scanner frame to project frame, `p = R * local + t`.

use nalgebra::{Matrix3, Matrix4, UnitQuaternion, Vector3};

/// Tolerance on `RᵀR = I` for matrices read from text files, which carry
/// only a few decimals.
const ORTHONORMAL_TOLERANCE: f64 = 1e-4;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    pub rotation: Matrix3<f64>,
    pub translation: Vector3<f64>,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("rotation is not orthonormal with determinant +1 (largest deviation {deviation:.2e})")]
pub struct NotRigid {
    pub deviation: f64,
}

impl Default for Pose {
    fn default() -> Self {
        Pose::identity()
    }
}

impl Pose {
    pub fn identity() -> Pose {
        Pose {
            rotation: Matrix3::identity(),
            translation: Vector3::zeros(),
        }
    }

    /// Checks that `rotation` is a proper rotation within text precision.
    pub fn new(rotation: Matrix3<f64>, translation: Vector3<f64>) -> Result<Pose, NotRigid> {
        // `f64::max` ignores NaN, so finiteness is checked on its own.
        if !rotation
            .iter()
            .chain(translation.iter())
            .all(|v| v.is_finite())
        {
            return Err(NotRigid {
                deviation: f64::INFINITY,
            });
        }
        let gram = rotation.transpose() * rotation - Matrix3::identity();
        let deviation = gram
            .iter()
            .fold(0.0f64, |m, v| m.max(v.abs()))
            .max((rotation.determinant() - 1.0).abs());
        if deviation <= ORTHONORMAL_TOLERANCE {
            Ok(Pose {
                rotation,
                translation,
            })
        } else {
            Err(NotRigid { deviation })
        }
    }

    /// A rotation about z by `heading` radians, then a translation.
    pub fn from_heading(heading: f64, translation: [f64; 3]) -> Pose {
        let rotation = *nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), heading).matrix();
        Pose {
            rotation,
            translation: Vector3::from(translation),
        }
    }

    pub fn from_quaternion(w: f64, x: f64, y: f64, z: f64, translation: [f64; 3]) -> Pose {
        let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
        Pose {
            rotation: *q.to_rotation_matrix().matrix(),
            translation: Vector3::from(translation),
        }
    }

    /// `(w, x, y, z)` with `w >= 0`, as E57 and PCD store it.
    pub fn quaternion(&self) -> [f64; 4] {
        let rot = nalgebra::Rotation3::from_matrix(&self.rotation);
        let q = UnitQuaternion::from_rotation_matrix(&rot);
        let s = if q.w < 0.0 { -1.0 } else { 1.0 };
        [s * q.w, s * q.i, s * q.j, s * q.k]
    }

    /// PTX stores the transform for row vectors: `[x y z 1] * M`, so the
    /// rotation is transposed and the translation is the last row.
    pub fn from_row_major_ptx(m: &Matrix4<f64>) -> Result<Pose, NotRigid> {
        let rotation = m.fixed_view::<3, 3>(0, 0).transpose();
        let translation = Vector3::new(m[(3, 0)], m[(3, 1)], m[(3, 2)]);
        Pose::new(rotation, translation)
    }

    /// The rotation nearest `linear` (its polar decomposition, through
    /// the SVD) with `translation`, and the scale `linear` applies besides
    /// it along the scanner's axes (negative along an axis it mirrors).
    /// `None` when `linear` is singular or not finite.
    pub fn nearest_rigid(
        linear: &Matrix3<f64>,
        translation: Vector3<f64>,
    ) -> Option<(Pose, [f64; 3])> {
        if !linear
            .iter()
            .chain(translation.iter())
            .all(|v| v.is_finite())
        {
            return None;
        }
        let svd = linear.svd(true, true);
        let (mut u, v_t) = (svd.u?, svd.v_t?);
        let sigma = svd.singular_values;
        if sigma.min() <= 1e-12 * sigma.max() {
            return None;
        }
        if (u * v_t).determinant() < 0.0 {
            // A mirror: the rotation keeps two axes, the scale flips one.
            u.column_mut(2).neg_mut();
        }
        let rotation = u * v_t;
        // Rᵀ·linear is the symmetric stretch left once the rotation is out.
        let stretch = rotation.transpose() * linear;
        let scale = [stretch[(0, 0)], stretch[(1, 1)], stretch[(2, 2)]];
        let pose = Pose {
            rotation,
            translation,
        };
        Some((pose, scale))
    }

    pub fn to_row_major_ptx(&self) -> Matrix4<f64> {
        let mut m = Matrix4::identity();
        m.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&self.rotation.transpose());
        m[(3, 0)] = self.translation.x;
        m[(3, 1)] = self.translation.y;
        m[(3, 2)] = self.translation.z;
        m
    }

    pub fn is_identity(&self) -> bool {
        *self == Pose::identity()
    }

    pub fn apply(&self, local: [f64; 3]) -> [f64; 3] {
        let p = self.rotation * Vector3::from(local) + self.translation;
        [p.x, p.y, p.z]
    }

    /// Project frame back to the scanner frame (`Rᵀ (p - t)`).
    pub fn apply_inverse(&self, project: [f64; 3]) -> [f64; 3] {
        let p = self.rotation.transpose() * (Vector3::from(project) - self.translation);
        [p.x, p.y, p.z]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ptx_matrix_round_trips_and_uses_row_vectors() {
        let pose = Pose::from_heading(0.5, [10.0, -3.0, 1.5]);
        let back = Pose::from_row_major_ptx(&pose.to_row_major_ptx()).unwrap();
        assert!((back.rotation - pose.rotation).norm() < 1e-15);
        let m = pose.to_row_major_ptx();
        let row = nalgebra::RowVector4::new(1.0, 2.0, 3.0, 1.0) * m;
        let p = pose.apply([1.0, 2.0, 3.0]);
        for i in 0..3 {
            assert!((row[i] - p[i]).abs() < 1e-12);
        }
    }

    #[test]
    fn quaternion_round_trips() {
        let pose = Pose::from_heading(2.9, [1.0, 2.0, 3.0]);
        let [w, x, y, z] = pose.quaternion();
        let back = Pose::from_quaternion(w, x, y, z, [1.0, 2.0, 3.0]);
        assert!((back.rotation - pose.rotation).norm() < 1e-12);
        assert!(w >= 0.0);
    }

    #[test]
    fn scaling_matrix_is_not_rigid() {
        assert!(Pose::new(Matrix3::identity() * 2.0, Vector3::zeros()).is_err());
        assert!(Pose::new(Matrix3::from_element(f64::NAN), Vector3::zeros()).is_err());
    }

    #[test]
    fn a_scaled_matrix_keeps_its_rotation_and_says_its_scale() {
        let turn = Pose::from_heading(0.7, [0.0; 3]).rotation;
        let linear = turn * Matrix3::from_diagonal(&Vector3::new(0.001, 0.001, 0.002));
        let (pose, scale) = Pose::nearest_rigid(&linear, Vector3::new(5.0, 6.0, 7.0)).unwrap();
        assert!((pose.rotation - turn).norm() < 1e-12);
        for (s, want) in scale.iter().zip([0.001, 0.001, 0.002]) {
            assert!((s - want).abs() < 1e-12, "{scale:?}");
        }
        let mirror = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0));
        let (pose, scale) = Pose::nearest_rigid(&mirror, Vector3::zeros()).unwrap();
        assert!((pose.rotation.determinant() - 1.0).abs() < 1e-12);
        assert!(scale.iter().filter(|s| **s < 0.0).count() == 1, "{scale:?}");
        assert!(Pose::nearest_rigid(&Matrix3::zeros(), Vector3::zeros()).is_none());
    }

    #[test]
    fn inverse_undoes_apply() {
        let pose = Pose::from_heading(-1.2, [500_000.0, 5_000_000.0, 300.0]);
        let p = pose.apply([1.234567, -2.5, 0.75]);
        let l = pose.apply_inverse(p);
        assert!((l[0] - 1.234567).abs() < 1e-9 && (l[1] + 2.5).abs() < 1e-9);
    }
}
