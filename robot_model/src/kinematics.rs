//! Forward kinematics and the geometric Jacobian.

use crate::chain::{ArmChain, DOF};
use nalgebra::{Isometry3, SMatrix, UnitQuaternion, Vector3};

/// A 6x7 matrix (Jacobian).
pub type Matrix6x7 = SMatrix<f64, 6, DOF>;

/// Poses of every link frame and of the TCP, in the base frame, at one configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frames {
    /// `links[i]`: pose of link frame i + 1 (the child of joint i + 1) in the base frame.
    pub links: [Isometry3<f64>; DOF],
    /// Pose of the TCP frame in the base frame.
    pub tcp: Isometry3<f64>,
}

impl ArmChain {
    /// Transform of link frame i + 1 in link frame i at joint angle `q` (rad).
    #[inline]
    pub fn joint_transform(&self, i: usize, q: f64) -> Isometry3<f64> {
        let j = &self.joints[i];
        j.origin * UnitQuaternion::from_axis_angle(&j.axis, q)
    }

    /// Forward kinematics at `q` (rad). Allocation-free.
    pub fn forward(&self, q: &[f64; DOF]) -> Frames {
        let mut links = [Isometry3::identity(); DOF];
        let mut t = Isometry3::identity();
        for i in 0..DOF {
            t *= self.joint_transform(i, q[i]);
            links[i] = t;
        }
        Frames {
            links,
            tcp: t * self.tcp,
        }
    }

    /// Geometric Jacobian of the TCP: rows 0-2 map dq to the TCP origin's linear velocity (m/s),
    /// rows 3-5 to the angular velocity (rad/s), both in base-frame axes.
    pub fn jacobian(&self, frames: &Frames) -> Matrix6x7 {
        let p = frames.tcp.translation.vector;
        let mut jac = Matrix6x7::zeros();
        for i in 0..DOF {
            let link = &frames.links[i];
            let z: Vector3<f64> = link.rotation * self.joints[i].axis.into_inner();
            let v = z.cross(&(p - link.translation.vector));
            jac.fixed_view_mut::<3, 1>(0, i).copy_from(&v);
            jac.fixed_view_mut::<3, 1>(3, i).copy_from(&z);
        }
        jac
    }
}
