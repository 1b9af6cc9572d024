//! Rigid-body dynamics of the arm: recursive Newton-Euler (inverse dynamics, gravity,
//! Coriolis and centrifugal torques), the joint-space mass matrix, an optional payload, and the
//! identified joint friction.
//!
//! Convention: tau = M(q) ddq + c(q, dq) + g(q), torques in Nm at the joints; gravity is
//! `gravity_in_base` (m/s^2, usually (0, 0, -9.81)).

use crate::chain::{ArmChain, BodyInertia, DOF};
use nalgebra::{Isometry3, Matrix3, SMatrix, Vector3};

/// Standard gravity along -z of the base frame, m/s^2.
pub const GRAVITY: Vector3<f64> = Vector3::new(0.0, 0.0, -9.81);

/// A grasped object: point mass at a point of the TCP frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Payload {
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass in the TCP frame, m.
    pub com_in_tcp: Vector3<f64>,
}

/// The arm's dynamic model: chain plus gravity and payload.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmDynamics {
    chain: ArmChain,
    bodies: [BodyInertia; DOF],
    gravity: Vector3<f64>,
}

impl ArmDynamics {
    /// Dynamics of `chain` under standard gravity, without payload.
    pub fn new(chain: ArmChain) -> Self {
        Self {
            bodies: chain.bodies,
            chain,
            gravity: GRAVITY,
        }
    }

    /// The kinematic chain.
    pub fn chain(&self) -> &ArmChain {
        &self.chain
    }

    /// Sets the gravity vector, base frame, m/s^2.
    pub fn set_gravity(&mut self, gravity_in_base: Vector3<f64>) {
        self.gravity = gravity_in_base;
    }

    /// Attaches (or with `None` removes) a payload to the last body.
    pub fn set_payload(&mut self, payload: Option<Payload>) {
        self.bodies = self.chain.bodies;
        if let Some(p) = payload {
            let point = BodyInertia {
                mass: p.mass,
                com: self.chain.tcp.transform_point(&p.com_in_tcp.into()).coords,
                inertia: Matrix3::zeros(),
            };
            self.bodies[DOF - 1] = self.bodies[DOF - 1].combine(&point);
        }
    }

    /// Inverse dynamics: the torques (Nm) that produce `ddq` at (`q`, `dq`), with gravity if
    /// `with_gravity`. Allocation-free.
    pub fn rnea(
        &self,
        q: &[f64; DOF],
        dq: &[f64; DOF],
        ddq: &[f64; DOF],
        with_gravity: bool,
    ) -> [f64; DOF] {
        let mut x = [Isometry3::identity(); DOF];
        let mut omega = [Vector3::zeros(); DOF];
        let mut alpha = [Vector3::zeros(); DOF];
        let mut force = [Vector3::zeros(); DOF];
        let mut moment = [Vector3::zeros(); DOF];
        // The base accelerates against gravity: the classic way to include it.
        let mut acc = if with_gravity {
            -self.gravity
        } else {
            Vector3::zeros()
        };
        let (mut w, mut dw) = (Vector3::zeros(), Vector3::zeros());
        for i in 0..DOF {
            x[i] = self.chain.joint_transform(i, q[i]);
            let rt = x[i].rotation.inverse();
            let p = x[i].translation.vector;
            let a = self.chain.joints[i].axis.into_inner();
            // Origin acceleration of frame i, from the parent's motion.
            let acc_i = rt * (acc + dw.cross(&p) + w.cross(&w.cross(&p)));
            let w_parent = rt * w;
            let w_i = w_parent + a * dq[i];
            let dw_i = rt * dw + w_parent.cross(&(a * dq[i])) + a * ddq[i];
            let b = &self.bodies[i];
            let acc_com = acc_i + dw_i.cross(&b.com) + w_i.cross(&w_i.cross(&b.com));
            force[i] = acc_com * b.mass;
            moment[i] = b.inertia * dw_i + w_i.cross(&(b.inertia * w_i));
            omega[i] = w_i;
            alpha[i] = dw_i;
            (acc, w, dw) = (acc_i, w_i, dw_i);
        }
        let _ = (omega, alpha);
        let mut tau = [0.0; DOF];
        let (mut f_child, mut n_child) = (Vector3::zeros(), Vector3::zeros());
        for i in (0..DOF).rev() {
            let b = &self.bodies[i];
            // Child wrench expressed in frame i.
            let (f_c, n_c, p_c) = if i + 1 < DOF {
                let r = x[i + 1].rotation;
                (r * f_child, r * n_child, x[i + 1].translation.vector)
            } else {
                (Vector3::zeros(), Vector3::zeros(), Vector3::zeros())
            };
            let f = force[i] + f_c;
            let n = moment[i] + n_c + b.com.cross(&force[i]) + p_c.cross(&f_c);
            tau[i] = n.dot(&self.chain.joints[i].axis);
            (f_child, n_child) = (f, n);
        }
        tau
    }

    /// Gravity torques g(q), Nm.
    pub fn gravity(&self, q: &[f64; DOF]) -> [f64; DOF] {
        self.rnea(q, &[0.0; DOF], &[0.0; DOF], true)
    }

    /// The torques (Nm) that hold `payload` against gravity at `q` (rad), as if it were a point
    /// mass at its centre of mass: `J_com^T (-m g)`. What [`ArmDynamics::set_payload`] adds to
    /// [`ArmDynamics::gravity`], at a fraction of a Newton-Euler pass. Allocation-free.
    pub fn payload_gravity(&self, q: &[f64; DOF], payload: &Payload) -> [f64; DOF] {
        let frames = self.chain.forward(q);
        let com = frames.tcp * nalgebra::Point3::from(payload.com_in_tcp);
        let weight = -self.gravity * payload.mass;
        core::array::from_fn(|i| {
            let link = &frames.links[i];
            let axis = link.rotation * self.chain.joints[i].axis.into_inner();
            axis.cross(&(com.coords - link.translation.vector))
                .dot(&weight)
        })
    }

    /// Coriolis and centrifugal torques c(q, dq), Nm.
    pub fn coriolis(&self, q: &[f64; DOF], dq: &[f64; DOF]) -> [f64; DOF] {
        self.rnea(q, dq, &[0.0; DOF], false)
    }

    /// Joint-space mass matrix M(q), kg m^2 (symmetric positive definite), by the composite
    /// rigid-body algorithm (Featherstone, spatial vectors angular part first).
    pub fn mass_matrix(&self, q: &[f64; DOF]) -> SMatrix<f64, DOF, DOF> {
        type M6 = SMatrix<f64, 6, 6>;
        let skew = |v: &Vector3<f64>| Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0);
        // Spatial inertia of each body about its link-frame origin, and the motion transform
        // from the parent's frame to each link frame.
        let mut composite = [M6::zeros(); DOF];
        let mut x_up = [M6::zeros(); DOF];
        for i in 0..DOF {
            let b = &self.bodies[i];
            let c = skew(&b.com);
            let mut inertia = M6::zeros();
            inertia
                .fixed_view_mut::<3, 3>(0, 0)
                .copy_from(&(b.inertia + c * c.transpose() * b.mass));
            inertia
                .fixed_view_mut::<3, 3>(0, 3)
                .copy_from(&(c * b.mass));
            inertia
                .fixed_view_mut::<3, 3>(3, 0)
                .copy_from(&(c.transpose() * b.mass));
            inertia
                .fixed_view_mut::<3, 3>(3, 3)
                .copy_from(&(Matrix3::identity() * b.mass));
            composite[i] = inertia;
            let t = self.chain.joint_transform(i, q[i]);
            let e = t.rotation.inverse().to_rotation_matrix().into_inner();
            let mut x = M6::zeros();
            x.fixed_view_mut::<3, 3>(0, 0).copy_from(&e);
            x.fixed_view_mut::<3, 3>(3, 0)
                .copy_from(&(-e * skew(&t.translation.vector)));
            x.fixed_view_mut::<3, 3>(3, 3).copy_from(&e);
            x_up[i] = x;
        }
        for i in (1..DOF).rev() {
            composite[i - 1] += x_up[i].transpose() * composite[i] * x_up[i];
        }
        let axis = |i: usize| {
            let a = self.chain.joints[i].axis;
            nalgebra::Vector6::new(a.x, a.y, a.z, 0.0, 0.0, 0.0)
        };
        let mut m = SMatrix::<f64, DOF, DOF>::zeros();
        for i in 0..DOF {
            let mut f = composite[i] * axis(i);
            m[(i, i)] = axis(i).dot(&f);
            let mut j = i;
            while j > 0 {
                f = x_up[j].transpose() * f;
                j -= 1;
                m[(i, j)] = axis(j).dot(&f);
                m[(j, i)] = m[(i, j)];
            }
        }
        m
    }

    /// The mass matrix by unit-acceleration inverse dynamics, column j being the torques of a
    /// unit acceleration of joint j at rest without gravity: an independent check of
    /// [`ArmDynamics::mass_matrix`].
    pub fn mass_matrix_by_rnea(&self, q: &[f64; DOF]) -> SMatrix<f64, DOF, DOF> {
        let mut m = SMatrix::<f64, DOF, DOF>::zeros();
        for j in 0..DOF {
            let mut e = [0.0; DOF];
            e[j] = 1.0;
            let column = self.rnea(q, &[0.0; DOF], &e, false);
            for i in 0..DOF {
                m[(i, j)] = column[i];
            }
        }
        // Symmetric by construction up to rounding: make it exactly so.
        (m + m.transpose()) * 0.5
    }
}

/// The Panda's identified joint friction (Gaz et al. 2019, REFERENCE.md section 4):
/// `tau_f = p1 / (1 + exp(-p2 (dq + p3))) - p1 / (1 + exp(-p2 p3))`, Nm, zero at rest.
pub mod friction {
    use super::DOF;

    const P1: [f64; DOF] = [0.54615, 0.87224, 0.64068, 1.2794, 0.83904, 0.30301, 0.56489];
    const P2: [f64; DOF] = [5.1181, 9.0657, 10.136, 5.5903, 8.3469, 17.133, 10.336];
    const P3: [f64; DOF] = [
        0.039533, 0.025882, -0.04607, 0.036194, 0.026226, -0.021047, 0.0035526,
    ];

    /// Friction torque of joint `i` at velocity `dq` (rad/s), Nm.
    pub fn torque(i: usize, dq: f64) -> f64 {
        let sigmoid = |x: f64| 1.0 / (1.0 + (-x).exp());
        P1[i] * sigmoid(P2[i] * (dq + P3[i])) - P1[i] * sigmoid(P2[i] * P3[i])
    }

    /// Friction torques of all joints, Nm.
    pub fn torques(dq: &[f64; DOF]) -> [f64; DOF] {
        core::array::from_fn(|i| torque(i, dq[i]))
    }
}
