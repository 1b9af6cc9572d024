//! The fake arm's second engine: the rigid-body model of the robot's description (`robot_model`)
//! integrated with the identified friction, and kinematic fingers that stop on the object
//! under the TCP. It is not an independent check of the model (the rapier engine is); it is
//! deterministic, allocation-free and needs no world, which in-process tests of the control
//! thread want. Objects do not move in it.
//!
//! Gravity is compensated, as the real arm does for its controller, so the commanded torques
//! drive `M(q) ddq = tau - c(q, dq) - tau_f(dq)`.

use crate::hand::FingerDrive;
use nalgebra::SVector;
use robot_model::{ArmDynamics, DOF, PANDA, friction};

/// Something the fake gripper can close on: a box or an elliptic cylinder standing on the
/// table, turned about the base z axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspableObject {
    /// Centre, base frame, m.
    pub centre_in_base_m: [f64; 3],
    /// Side lengths along the object's own axes, m.
    pub size_m: [f64; 3],
    /// Rotation of the object's x axis about the base z axis, rad.
    pub yaw_rad: f64,
    /// Round in plan (an ellipse of the size's x and y), not a box.
    pub round: bool,
}

impl GraspableObject {
    /// The object's width along the horizontal unit direction `d` (base frame), m.
    fn width_along(&self, d: [f64; 2]) -> f64 {
        let (s, c) = self.yaw_rad.sin_cos();
        // `d` in the object's frame.
        let (x, y) = (c * d[0] + s * d[1], -s * d[0] + c * d[1]);
        let [sx, sy, _] = self.size_m;
        if self.round {
            ((sx * x).powi(2) + (sy * y).powi(2)).sqrt()
        } else {
            sx * x.abs() + sy * y.abs()
        }
    }

    /// Whether `p` (base frame) is within `margin` of the object's box.
    fn holds(&self, p: [f64; 3], margin: f64) -> bool {
        let (s, c) = self.yaw_rad.sin_cos();
        let d = [
            p[0] - self.centre_in_base_m[0],
            p[1] - self.centre_in_base_m[1],
        ];
        let local = [
            c * d[0] + s * d[1],
            -s * d[0] + c * d[1],
            p[2] - self.centre_in_base_m[2],
        ];
        (0..3).all(|i| local[i].abs() <= self.size_m[i] / 2.0 + margin)
    }
}

/// Stiffness of the table under the model arm's TCP, N/m: a TCP pushed into it feels
/// this much force per metre of penetration.
const TABLE_STIFFNESS_N_PER_M: f64 = 1e4;

/// How far outside an object's box the TCP may be and still close on it, m.
const GRASP_CAPTURE_M: f64 = 0.01;

/// The model arm: joint state, fingers, the objects they can close on and the table.
#[derive(Debug, Clone)]
pub struct ModelArm {
    model: ArmDynamics,
    /// Joint positions, rad, and velocities, rad/s.
    q: [f64; DOF],
    dq: [f64; DOF],
    /// Finger distance, m.
    width_m: f64,
    objects: Vec<GraspableObject>,
    /// Height of the table top, base frame, m.
    table_top_z_m: Option<f64>,
}

impl ModelArm {
    /// The arm of `model` at rest at `q0` (rad), fingers open, nothing around it.
    pub fn new(model: ArmDynamics, q0: [f64; DOF]) -> Self {
        Self {
            model,
            q: q0,
            dq: [0.0; DOF],
            width_m: PANDA.hand.max_width_m,
            objects: Vec::new(),
            table_top_z_m: None,
        }
    }

    /// A table at `z_m` (base frame, m).
    pub fn with_table(mut self, z_m: f64) -> Self {
        self.table_top_z_m = Some(z_m);
        self
    }

    /// The objects the fingers can close on.
    pub fn with_objects(mut self, objects: Vec<GraspableObject>) -> Self {
        self.objects = objects;
        self
    }

    /// Joint positions, rad.
    pub fn q(&self) -> [f64; DOF] {
        self.q
    }

    /// Joint velocities, rad/s.
    pub fn dq(&self) -> [f64; DOF] {
        self.dq
    }

    /// Puts the joints at `q` (rad), keeping the velocities.
    pub fn set_q(&mut self, q: [f64; DOF]) {
        self.q = q;
    }

    /// Integrates `dt_s` under `tau` (Nm, gravity excluded); false, leaving the state, if the
    /// mass matrix is not positive definite.
    pub fn step(&mut self, tau: &[f64; DOF], dt_s: f64) -> bool {
        step(&self.model, &mut self.q, &mut self.dq, tau, dt_s)
    }

    /// Brakes on: the joints stop where they are.
    pub fn brake(&mut self) {
        self.dq = [0.0; DOF];
    }

    /// The table's push on a TCP below its top, N (0 without a table).
    pub fn table_force_n(&self) -> f64 {
        let Some(table) = self.table_top_z_m else {
            return 0.0;
        };
        let z = self.model.chain().forward(&self.q).tcp.translation.vector.z;
        TABLE_STIFFNESS_N_PER_M * (table - z).max(0.0)
    }

    /// Width across the fingers (along the TCP's y axis) of the object between them, if any, m.
    fn object_at_tcp(&self) -> Option<f64> {
        let tcp = self.model.chain().forward(&self.q).tcp;
        let t = tcp.translation.vector;
        let y = tcp.rotation * nalgebra::Vector3::y();
        let across = nalgebra::Vector2::new(y.x, y.y);
        let across = if across.norm() > 1e-6 {
            across.normalize()
        } else {
            nalgebra::Vector2::x()
        };
        self.objects
            .iter()
            .find(|o| o.holds([t.x, t.y, t.z], GRASP_CAPTURE_M))
            .map(|o| {
                o.width_along([across.x, across.y])
                    .min(PANDA.hand.max_width_m)
            })
    }
}

impl FingerDrive for ModelArm {
    /// Moves at the speed; closing, the fingers stop on the object between them.
    fn drive_fingers(&mut self, width_m: f64, speed_m_per_s: f64, _force_n: f64) {
        let step = speed_m_per_s * 1e-3;
        let mut w = self.width_m + (width_m - self.width_m).clamp(-step, step);
        if w < self.width_m
            && let Some(object) = self.object_at_tcp()
            && self.width_m >= object
        {
            w = w.max(object);
        }
        self.width_m = w.clamp(0.0, PANDA.hand.max_width_m);
    }

    fn finger_width_m(&self) -> f64 {
        self.width_m
    }
}

/// Advances `q` (rad) and `dq` (rad/s) by `dt_s` under torques `tau` (Nm, gravity excluded),
/// semi-implicit Euler. Allocation-free. Returns false, leaving the state, if the mass matrix
/// is not positive definite (it always is for a valid model).
fn step(
    model: &ArmDynamics,
    q: &mut [f64; DOF],
    dq: &mut [f64; DOF],
    tau: &[f64; DOF],
    dt_s: f64,
) -> bool {
    let c = model.coriolis(q, dq);
    let f = friction::torques(dq);
    let rhs = SVector::<f64, DOF>::from_fn(|i, _| tau[i] - c[i] - f[i]);
    let Some(cholesky) = model.mass_matrix(q).cholesky() else {
        return false;
    };
    let ddq = cholesky.solve(&rhs);
    for i in 0..DOF {
        dq[i] += ddq[i] * dt_s;
        q[i] += dq[i] * dt_s;
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use robot_model::PANDA;

    #[test]
    fn a_torque_on_one_joint_accelerates_by_the_inverse_mass_matrix() {
        let model = ArmDynamics::new(PANDA.chain().unwrap());
        let q0 = [0.0, -0.78, 0.0, -2.36, 0.0, 1.57, 0.78];
        let (mut q, mut dq) = (q0, [0.0; DOF]);
        let mut tau = [0.0; DOF];
        tau[6] = 0.5;
        assert!(step(&model, &mut q, &mut dq, &tau, 1e-3));
        let expected = model
            .mass_matrix(&q0)
            .cholesky()
            .unwrap()
            .solve(&SVector::<f64, DOF>::from_fn(|i, _| tau[i]));
        for i in 0..DOF {
            assert!((dq[i] - expected[i] * 1e-3).abs() < 1e-12, "joint {i}");
        }
    }

    #[test]
    fn friction_is_zero_at_rest_and_opposes_motion() {
        for i in 0..DOF {
            assert!(friction::torque(i, 0.0).abs() < 1e-15);
            assert!(friction::torque(i, 0.5) > 0.0 && friction::torque(i, -0.5) < 0.0);
        }
    }
}
