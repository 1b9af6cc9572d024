//! What a robot is, as one value: its hardware limits, the rules of its 1 kHz interface, its
//! hand, its URDF and its ready pose. These are properties of the robot, not settings:
//! configuration may only tighten them, and a fake robot enforces these values, never the
//! configured ones.

use crate::chain::{ArmChain, DOF, ModelError};
use crate::dynamics::Payload;
use nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// Limits of one arm, per joint 1..7.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmLimits {
    /// Lower joint position limits, rad.
    pub q_min_rad: [f64; DOF],
    /// Upper joint position limits, rad.
    pub q_max_rad: [f64; DOF],
    /// Joint velocity limits, rad/s.
    pub dq_max_rad_per_s: [f64; DOF],
    /// Joint acceleration limits, rad/s^2.
    pub ddq_max_rad_per_s2: [f64; DOF],
    /// Joint jerk limits, rad/s^3.
    pub jerk_max_rad_per_s3: [f64; DOF],
    /// Joint torque limits, Nm.
    pub tau_max_nm: [f64; DOF],
    /// Largest rate of change of a commanded torque, Nm/s.
    pub torque_rate_max_nm_per_s: f64,
}

/// The rules of the robot's 1 kHz torque interface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlInterface {
    /// The control period, ns: the robot sends one state every period.
    pub control_period_ns: u64,
    /// Consecutive lost commands the robot tolerates; one more stops it with
    /// `communication_constraints_violation`.
    pub max_lost_commands: u32,
    /// Commands over which the robot reports its `control_command_success_rate`.
    pub command_success_window: usize,
    /// The longest `controller.arm_lost_timeout_ms` may be, ms: the FCI client's own read
    /// time-out, after which a silent robot is noticed whatever is configured (the robot brakes
    /// by itself 20 ms into a silence). Longer than the 10 ms default only for simulations whose
    /// time stands still while the host deschedules them.
    pub max_arm_lost_timeout_ms: u32,
}

/// The hand on the flange.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandSpec {
    /// Mass with its fingers, kg: the end effector the model has, and the one Desk must be set to.
    pub mass_kg: f64,
    /// Widest opening (finger distance), m.
    pub max_width_m: f64,
    /// Continuous grasp force, N: `controller.max_grasp_force_n` may only be lower.
    pub continuous_force_n: f64,
    /// Speed of the fingers used by grasps and moves, m/s (finger distance).
    pub finger_speed_m_per_s: f64,
    /// The TCP's origin in the flange frame, m.
    pub tcp_in_flange_m: [f64; 3],
    /// The TCP frame's rotation about the flange's z axis, rad.
    pub tcp_yaw_in_flange_rad: f64,
}

impl HandSpec {
    /// The TCP frame's pose in the flange frame (the robot's `F_T_EE`).
    pub fn tcp_in_flange(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::from(Vector3::from(self.tcp_in_flange_m)),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.tcp_yaw_in_flange_rad),
        )
    }

    /// A point of the flange frame in the TCP frame, m.
    pub fn flange_to_tcp(&self, point_in_flange_m: [f64; 3]) -> Vector3<f64> {
        let from_tcp_origin =
            Vector3::from(point_in_flange_m) - Vector3::from(self.tcp_in_flange_m);
        Rotation3::from_axis_angle(&Vector3::z_axis(), -self.tcp_yaw_in_flange_rad)
            * from_tcp_origin
    }

    /// A point of the TCP frame in the flange frame, m.
    pub fn tcp_to_flange(&self, point_in_tcp_m: &Vector3<f64>) -> [f64; 3] {
        let p = Rotation3::from_axis_angle(&Vector3::z_axis(), self.tcp_yaw_in_flange_rad)
            * point_in_tcp_m
            + Vector3::from(self.tcp_in_flange_m);
        [p.x, p.y, p.z]
    }

    /// A load of `mass_kg` whose centre of mass is at `com_in_flange_m` (flange frame, m), as
    /// the model takes it; None when it weighs nothing.
    pub fn flange_load(&self, mass_kg: f64, com_in_flange_m: [f64; 3]) -> Option<Payload> {
        (mass_kg > 0.0).then(|| Payload {
            mass: mass_kg,
            com_in_tcp: self.flange_to_tcp(com_in_flange_m),
        })
    }
}

/// One robot: everything the controller, the planner of motions and a fake robot need to know
/// about it. A new robot is described by one of these; what else choosing it takes is listed
/// in docs/extending.md.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotSpec {
    /// Its name in configuration and messages.
    pub name: &'static str,
    /// Hardware limits.
    pub limits: ArmLimits,
    /// The rules of its 1 kHz interface.
    pub interface: ControlInterface,
    /// The hand on its flange.
    pub hand: HandSpec,
    /// Its URDF: the kinematic chain and the link inertias, hand included.
    pub urdf: &'static str,
    /// The URDF link that is the TCP.
    pub tcp_link: &'static str,
    /// The ready pose, rad.
    pub ready_q_rad: [f64; DOF],
}

impl RobotSpec {
    /// The kinematic chain from the base to the TCP, from its URDF.
    pub fn chain(&self) -> Result<ArmChain, ModelError> {
        ArmChain::from_urdf_str(self.urdf, self.tcp_link)
    }
}
