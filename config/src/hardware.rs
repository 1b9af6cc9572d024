//! The Franka Emika Panda's hardware limits (REFERENCE.md section 3) and the rules of its 1 kHz
//! interface (section 5). These are properties of the robot, not settings: configuration may
//! only tighten them, and the fake arm enforces these values, never the configured ones.

/// Joints of the Panda arm.
pub const N_JOINTS: usize = 7;

/// Limits of one arm, per joint 1..7.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmLimits {
    /// Lower joint position limits, rad.
    pub q_min_rad: [f64; N_JOINTS],
    /// Upper joint position limits, rad.
    pub q_max_rad: [f64; N_JOINTS],
    /// Joint velocity limits, rad/s.
    pub dq_max_rad_per_s: [f64; N_JOINTS],
    /// Joint acceleration limits, rad/s^2.
    pub ddq_max_rad_per_s2: [f64; N_JOINTS],
    /// Joint jerk limits, rad/s^3.
    pub jerk_max_rad_per_s3: [f64; N_JOINTS],
    /// Joint torque limits, Nm.
    pub tau_max_nm: [f64; N_JOINTS],
    /// Largest rate of change of a commanded torque, Nm/s.
    pub torque_rate_max_nm_per_s: f64,
}

/// The Panda (FER) as Franka documents it.
pub const PANDA: ArmLimits = ArmLimits {
    q_min_rad: [
        -2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973,
    ],
    q_max_rad: [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973],
    dq_max_rad_per_s: [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61],
    ddq_max_rad_per_s2: [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0],
    jerk_max_rad_per_s3: [7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0],
    tau_max_nm: [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0],
    torque_rate_max_nm_per_s: 1000.0,
};

/// The robot's control period, ns: it sends one state every 1 ms.
pub const CONTROL_PERIOD_NS: u64 = 1_000_000;

/// Consecutive lost commands the robot tolerates; one more stops it with
/// `communication_constraints_violation`.
pub const MAX_LOST_COMMANDS: u32 = 20;

/// The longest `controller.arm_lost_timeout_ms` may be, ms: franka-rs's own read time-out, after
/// which the `fci` backend notices a silent robot whatever is configured (the robot brakes by
/// itself 20 ms into a silence). Longer than the 10 ms default only for simulations whose time
/// stands still while the host deschedules them (lockstep runs, tests on a shared machine).
pub const MAX_ARM_LOST_TIMEOUT_MS: u32 = 1000;

/// Commands over which the robot reports its `control_command_success_rate` (the last 100).
pub const COMMAND_SUCCESS_WINDOW: usize = 100;

/// The Franka Hand's mass with its two fingers, kg (REFERENCE.md section 4: 0.73 kg and
/// 0.015 kg a finger): the end effector the controller's model has, and the one Desk must be
/// set to.
pub const FRANKA_HAND_MASS_KG: f64 = 0.73 + 2.0 * 0.015;

/// Widest opening of the Franka Hand (finger distance), m.
pub const GRIPPER_MAX_WIDTH_M: f64 = 0.08;

/// The Franka Hand's continuous grasp force, N (its peak, 140 N, only for 2 s at most):
/// `controller.max_grasp_force_n` may only be lower.
pub const GRIPPER_CONTINUOUS_FORCE_N: f64 = 70.0;

/// Speed of the Franka Hand's fingers used by grasps and moves, m/s (finger distance).
pub const GRIPPER_SPEED_M_PER_S: f64 = 0.1;
