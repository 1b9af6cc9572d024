//! Rigid poses on the wire.

use crate::validate::{Rejection, finite};
use iceoryx2::prelude::ZeroCopySend;

/// How far from 1 a quaternion's norm may be before a reader rejects it.
pub const UNIT_QUATERNION_TOLERANCE: f64 = 1e-6;

/// Pose of a child frame in a parent frame (which one is named by the field holding it):
/// `p_parent = R(rotation_xyzw) p_child + translation_m`.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct Pose {
    /// Origin of the child frame in the parent frame, m.
    pub translation_m: [f64; 3],
    /// Orientation as a unit quaternion (x, y, z, w), Hamilton convention.
    pub rotation_xyzw: [f64; 4],
}

impl Default for Pose {
    fn default() -> Self {
        Self::IDENTITY
    }
}

/// Two camera poses closer than this are the same extrinsics, m ...
pub const EXTRINSICS_TOLERANCE_M: f64 = 1e-3;
/// ... and this, rad.
pub const EXTRINSICS_TOLERANCE_RAD: f64 = 1e-3;

impl Pose {
    /// How far `other` is from this pose: the distance between the origins, m, and the angle
    /// of the rotation between them, rad.
    pub fn offset_from(&self, other: &Pose) -> (f64, f64) {
        let d = (0..3)
            .map(|i| (self.translation_m[i] - other.translation_m[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        let norm = |q: &[f64; 4]| q.iter().map(|c| c * c).sum::<f64>().sqrt();
        let dot: f64 = (0..4)
            .map(|i| self.rotation_xyzw[i] * other.rotation_xyzw[i])
            .sum::<f64>()
            / (norm(&self.rotation_xyzw) * norm(&other.rotation_xyzw));
        // A zero quaternion (never valid on the wire) gives NaN: report it as far as can be.
        let angle = if dot.is_finite() {
            2.0 * dot.abs().min(1.0).acos()
        } else {
            std::f64::consts::PI
        };
        (d, angle)
    }

    /// Why `seen` (a camera pose a frame or a grounding carries) is not the `configured`
    /// extrinsics, beyond [`EXTRINSICS_TOLERANCE_M`] and [`EXTRINSICS_TOLERANCE_RAD`].
    pub fn extrinsics_mismatch(seen: &Pose, configured: &Pose) -> Option<String> {
        let (d, a) = seen.offset_from(configured);
        (d > EXTRINSICS_TOLERANCE_M || a > EXTRINSICS_TOLERANCE_RAD).then(|| {
            format!(
                "its camera_in_base is {:.1} mm and {:.2} mrad from [camera] camera_in_base: \
                 the camera is placed otherwise than this host's configuration says",
                d * 1e3,
                a * 1e3
            )
        })
    }

    /// The identity pose.
    pub const IDENTITY: Self = Self {
        translation_m: [0.0; 3],
        rotation_xyzw: [0.0, 0.0, 0.0, 1.0],
    };

    /// `R v`: `v` (child-frame axes) expressed in parent-frame axes.
    pub fn rotate(&self, v: [f64; 3]) -> [f64; 3] {
        let [x, y, z, w] = self.rotation_xyzw;
        // v + 2 w (r x v) + 2 r x (r x v), r = (x, y, z)
        let cross = |a: [f64; 3], b: [f64; 3]| {
            [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ]
        };
        let r = [x, y, z];
        let t = cross(r, v).map(|c| 2.0 * c);
        let u = cross(r, t);
        [
            v[0] + w * t[0] + u[0],
            v[1] + w * t[1] + u[1],
            v[2] + w * t[2] + u[2],
        ]
    }

    /// `R^T v`: `v` (parent-frame axes) expressed in child-frame axes.
    pub fn rotate_inverse(&self, v: [f64; 3]) -> [f64; 3] {
        let [x, y, z, w] = self.rotation_xyzw;
        Pose {
            translation_m: [0.0; 3],
            rotation_xyzw: [-x, -y, -z, w],
        }
        .rotate(v)
    }

    /// A point given in the child frame, in the parent frame, m.
    pub fn transform_point(&self, p: [f64; 3]) -> [f64; 3] {
        let r = self.rotate(p);
        [
            r[0] + self.translation_m[0],
            r[1] + self.translation_m[1],
            r[2] + self.translation_m[2],
        ]
    }

    /// A point given in the parent frame, in the child frame, m.
    pub fn inverse_transform_point(&self, p: [f64; 3]) -> [f64; 3] {
        let t = self.translation_m;
        self.rotate_inverse([p[0] - t[0], p[1] - t[1], p[2] - t[2]])
    }

    /// Finite numbers and a unit quaternion.
    pub fn check(&self, field: &'static str) -> Result<(), Rejection> {
        finite(field, &self.translation_m)?;
        finite(field, &self.rotation_xyzw)?;
        let norm = self.rotation_xyzw.iter().map(|c| c * c).sum::<f64>().sqrt();
        if (norm - 1.0).abs() > UNIT_QUATERNION_TOLERANCE {
            return Err(Rejection::NotUnitQuaternion { field, norm });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12)
    }

    #[test]
    fn rotation_about_z_by_a_quarter_turn() {
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let p = Pose {
            translation_m: [1.0, 2.0, 3.0],
            rotation_xyzw: [0.0, 0.0, h, h],
        };
        assert!(close(p.rotate([1.0, 0.0, 0.0]), [0.0, 1.0, 0.0]));
        assert!(close(p.transform_point([1.0, 0.0, 0.0]), [1.0, 3.0, 3.0]));
        assert!(close(
            p.inverse_transform_point([1.0, 3.0, 3.0]),
            [1.0, 0.0, 0.0]
        ));
        assert!(close(
            p.rotate_inverse(p.rotate([0.3, -0.2, 0.9])),
            [0.3, -0.2, 0.9]
        ));
    }

    #[test]
    fn rejects_non_unit_and_nan() {
        assert!(Pose::IDENTITY.check("p").is_ok());
        let mut p = Pose::IDENTITY;
        p.rotation_xyzw[3] = 0.9;
        assert!(matches!(
            p.check("p"),
            Err(Rejection::NotUnitQuaternion { .. })
        ));
        p = Pose::IDENTITY;
        p.translation_m[1] = f64::NAN;
        assert_eq!(
            p.check("p"),
            Err(Rejection::NonFinite {
                field: "p",
                index: 1
            })
        );
    }

    #[test]
    fn a_quaternion_a_reader_accepts_is_the_same_extrinsics_as_its_normalised_self() {
        let mut seen = Pose::IDENTITY;
        seen.rotation_xyzw[3] = 1.0 - 0.9 * UNIT_QUATERNION_TOLERANCE;
        assert!(seen.check("seen").is_ok());
        assert_eq!(Pose::extrinsics_mismatch(&seen, &Pose::IDENTITY), None);
        let turned = Pose {
            translation_m: [0.0; 3],
            rotation_xyzw: [0.0, 0.0, (0.001f64).sin(), (0.001f64).cos()],
        };
        let (d, a) = turned.offset_from(&Pose::IDENTITY);
        assert_eq!(d, 0.0);
        assert!((a - 0.002).abs() < 1e-9, "{a}");
    }
}
