//! The 1 kHz arm interface: state from the arm, torques to it, and gripper commands.
//!
//! Mirrors the real robot's contract (REFERENCE.md section 5): the arm is the clock and sends a
//! state every 1 ms; the controller answers each with a torque command that excludes gravity.

use crate::validate::{Rejection, Validate, finite, within};
use crate::wire_code::WireCode;
use iceoryx2::prelude::ZeroCopySend;

/// Joints of the Panda arm.
pub const N_JOINTS: usize = 7;

/// [`ArmState::grasped`] of a hand that is not heard.
pub const GRASP_UNHEARD: u8 = 2;

/// Bits of [`ArmState::error_flags`].
pub mod error_flags {
    /// A joint reached its position limit.
    pub const JOINT_POSITION_LIMIT: u32 = 1 << 0;
    /// A joint exceeded its velocity limit.
    pub const JOINT_VELOCITY_LIMIT: u32 = 1 << 1;
    /// A commanded torque exceeded its limit.
    pub const TORQUE_LIMIT: u32 = 1 << 2;
    /// The commanded torque changed faster than 1000 Nm/s.
    pub const TORQUE_RATE_LIMIT: u32 = 1 << 3;
    /// More than 20 consecutive commands were lost ("communication_constraints_violation").
    pub const COMMUNICATION_CONSTRAINTS: u32 = 1 << 4;
    /// External force beyond the reflex threshold.
    pub const COLLISION: u32 = 1 << 5;
    /// A joint torque beyond the robot's own collision threshold.
    pub const JOINT_REFLEX: u32 = 1 << 6;
    /// Any other error a real robot reports (its name is in the controller's log).
    pub const OTHER_ROBOT_ERROR: u32 = 1 << 7;
    /// The robot is not available to external control: its user stop is pressed, it is being
    /// guided by hand, or it is in another mode.
    pub const USER_STOPPED: u32 = 1 << 8;
    /// The robot ended external control without being asked (preempted, refused, aborted),
    /// or could not be set up; latched by the controller until a recovery is asked for.
    pub const MOTION_ABORTED: u32 = 1 << 9;
    /// Every defined bit.
    pub const ALL: u32 = (1 << 10) - 1;

    /// libfranka's name of each bit (`franka::Errors`), with a gloss where the name alone does
    /// not say what happened.
    pub const NAMES: [(u32, &str); 10] = [
        (JOINT_POSITION_LIMIT, "joint_position_limits_violation"),
        (JOINT_VELOCITY_LIMIT, "joint_velocity_violation"),
        (TORQUE_LIMIT, "tau_J_range_violation"),
        (TORQUE_RATE_LIMIT, "controller_torque_discontinuity"),
        (
            COMMUNICATION_CONSTRAINTS,
            "communication_constraints_violation",
        ),
        (COLLISION, "cartesian_reflex (collision)"),
        (JOINT_REFLEX, "joint_reflex (collision)"),
        (OTHER_ROBOT_ERROR, "another robot error"),
        (
            USER_STOPPED,
            "user_stopped (user stop, hand guiding or another mode)",
        ),
        (
            MOTION_ABORTED,
            "motion_aborted (the robot ended external control)",
        ),
    ];

    /// The names of the bits set in the flags, comma-separated, as `Display` (allocation-free).
    #[derive(Debug, Clone, Copy)]
    pub struct Names(pub u32);

    impl core::fmt::Display for Names {
        fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
            let mut first = true;
            for (bit, name) in NAMES {
                if self.0 & bit != 0 {
                    if !first {
                        f.write_str(", ")?;
                    }
                    f.write_str(name)?;
                    first = false;
                }
            }
            Ok(())
        }
    }
}

/// The arm's state, sent every 1 ms.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("igrasp.ArmState.v1")]
#[repr(C)]
pub struct ArmState {
    /// Sequence number, +1 per 1 ms cycle from 0 at arm start; the torque command echoes it.
    pub seq: u64,
    /// The arm's own clock, ns since the arm started.
    pub robot_time_ns: u64,
    /// When the state was published, CLOCK_MONOTONIC ns on the host.
    pub published_ns: u64,
    /// Measured joint positions, rad.
    pub q: [f64; N_JOINTS],
    /// Measured joint velocities, rad/s.
    pub dq: [f64; N_JOINTS],
    /// Measured link-side joint torques over the cycle that ended at this state, gravity
    /// excluded, Nm: what the motion of that cycle needed (`M(q) ddq + c(q, dq)`) plus any
    /// external torque. (A real Panda's tau_J includes gravity: its bridge subtracts `g(q)`.)
    pub tau_measured: [f64; N_JOINTS],
    /// Torques commanded in the last cycle (without gravity), Nm.
    pub tau_commanded: [f64; N_JOINTS],
    /// Gripper finger distance, m.
    pub gripper_width_m: f64,
    /// Fraction of the last 100 commands that arrived in time, in [0, 1].
    pub control_command_success_rate: f64,
    /// [`error_flags`] bits; 0 when healthy.
    pub error_flags: u32,
    /// 1 while the gripper holds an object, 0 when it does not, [`GRASP_UNHEARD`] when the hand
    /// is not heard (nothing can be said either way).
    pub grasped: u8,
    /// Zero; keeps the layout free of implicit padding.
    pub reserved: [u8; 3],
}

/// The physical range of the joints of every arm the system drives, per joint 1..7: the
/// envelope a measured [`ArmState`] is checked against (with the margins below). Each robot's
/// description (`robot_model`) is tested to lie within it; a robot with wider joints widens it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointEnvelope {
    /// Lower joint position limits, rad.
    pub q_min_rad: [f64; N_JOINTS],
    /// Upper joint position limits, rad.
    pub q_max_rad: [f64; N_JOINTS],
    /// Joint velocity limits (magnitude), rad/s.
    pub dq_max_rad_per_s: [f64; N_JOINTS],
    /// Joint torque limits (magnitude), Nm.
    pub tau_max_nm: [f64; N_JOINTS],
}

/// The envelope of the supported arms: the Panda (FER) as Franka documents it.
pub const ARM_ENVELOPE: JointEnvelope = JointEnvelope {
    q_min_rad: [
        -2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973,
    ],
    q_max_rad: [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973],
    dq_max_rad_per_s: [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61],
    tau_max_nm: [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0],
};

/// How far a measured joint may lie outside its hardware limits before the state is refused, rad.
pub const JOINT_LIMIT_MARGIN_RAD: f64 = 0.1;
/// Largest measured |dq| accepted, as a multiple of the hardware velocity limit.
pub const VELOCITY_MARGIN: f64 = 1.5;
/// Largest measured or commanded |tau| accepted, as a multiple of the hardware torque limit.
pub const TORQUE_MARGIN: f64 = 2.0;

/// `|values[i]| <= scale * limits[i]` for every joint (and finite).
fn bounded(
    field: &'static str,
    values: &[f64; N_JOINTS],
    limits: &[f64; N_JOINTS],
    scale: f64,
) -> Result<(), Rejection> {
    for i in 0..N_JOINTS {
        let max = scale * limits[i];
        within(field, &values[i..=i], -max, max).map_err(|e| e.at_index(i))?;
    }
    Ok(())
}

impl Validate for ArmState {
    /// Besides finiteness, the state must be physically plausible: positions within
    /// [`ARM_ENVELOPE`] plus [`JOINT_LIMIT_MARGIN_RAD`], velocities within
    /// [`VELOCITY_MARGIN`] times theirs, torques within [`TORQUE_MARGIN`] times theirs. A huge
    /// but finite value would otherwise overflow the dynamics downstream.
    fn validate(&self) -> Result<(), Rejection> {
        let hw = &ARM_ENVELOPE;
        for i in 0..N_JOINTS {
            within(
                "arm.q",
                &self.q[i..=i],
                hw.q_min_rad[i] - JOINT_LIMIT_MARGIN_RAD,
                hw.q_max_rad[i] + JOINT_LIMIT_MARGIN_RAD,
            )
            .map_err(|e| e.at_index(i))?;
        }
        bounded("arm.dq", &self.dq, &hw.dq_max_rad_per_s, VELOCITY_MARGIN)?;
        bounded(
            "arm.tau_measured",
            &self.tau_measured,
            &hw.tau_max_nm,
            TORQUE_MARGIN,
        )?;
        bounded(
            "arm.tau_commanded",
            &self.tau_commanded,
            &hw.tau_max_nm,
            TORQUE_MARGIN,
        )?;
        within("arm.gripper_width_m", &[self.gripper_width_m], 0.0, 0.1)?;
        within(
            "arm.control_command_success_rate",
            &[self.control_command_success_rate],
            0.0,
            1.0,
        )?;
        if self.error_flags & !error_flags::ALL != 0 {
            return Err(Rejection::UnknownCode {
                field: "arm.error_flags",
                value: self.error_flags,
            });
        }
        if self.grasped > GRASP_UNHEARD {
            return Err(Rejection::UnknownCode {
                field: "arm.grasped",
                value: u32::from(self.grasped),
            });
        }
        Ok(())
    }
}

/// Joint torques answering one arm state. Gravity is excluded: the arm compensates it itself.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("igrasp.TorqueCommand.v1")]
#[repr(C)]
pub struct TorqueCommand {
    /// [`ArmState::seq`] of the state this command answers.
    pub state_seq: u64,
    /// When the command was published, CLOCK_MONOTONIC ns.
    pub published_ns: u64,
    /// Joint torques, Nm.
    pub tau: [f64; N_JOINTS],
}

impl Validate for TorqueCommand {
    fn validate(&self) -> Result<(), Rejection> {
        finite("torque.tau", &self.tau)
    }
}

crate::wire_code! {
    /// What the gripper is told.
    pub enum GripperAction {
        /// Move the fingers to `width_m` at `speed_m_per_s`.
        Move = 1,
        /// Close on an object of `width_m` with `force_n`; succeeds when the final width is
        /// within (`width_m - epsilon_inner_m`, `width_m + epsilon_outer_m`).
        Grasp = 2,
        /// Stop the fingers.
        Stop = 3,
        /// Calibrate by opening fully.
        Homing = 4,
    }
}

/// A gripper command.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("igrasp.GripperCommand.v1")]
#[repr(C)]
pub struct GripperCommand {
    /// Identifier, unique per run.
    pub command_id: u64,
    /// Target finger distance, m, in [0, 0.08].
    pub width_m: f64,
    /// Finger speed, m/s, in [0, 0.2].
    pub speed_m_per_s: f64,
    /// Grasp force, N, in [0, 140].
    pub force_n: f64,
    /// Grasp tolerance below `width_m`, m.
    pub epsilon_inner_m: f64,
    /// Grasp tolerance above `width_m`, m.
    pub epsilon_outer_m: f64,
    /// A [`GripperAction`] code.
    pub action: u8,
    /// Zero; keeps the layout free of implicit padding.
    pub reserved: [u8; 7],
}

impl Default for GripperCommand {
    fn default() -> Self {
        Self {
            command_id: 0,
            width_m: 0.08,
            speed_m_per_s: 0.1,
            force_n: 60.0,
            epsilon_inner_m: 0.005,
            epsilon_outer_m: 0.005,
            action: GripperAction::Move as u8,
            reserved: [0; 7],
        }
    }
}

impl GripperCommand {
    /// The action.
    pub fn action(&self) -> Result<GripperAction, Rejection> {
        GripperAction::decode("gripper.action", self.action)
    }
}

impl Validate for GripperCommand {
    fn validate(&self) -> Result<(), Rejection> {
        self.action()?;
        within(
            "gripper.width_m",
            &[self.width_m],
            0.0,
            crate::motion::MAX_GRIPPER_WIDTH_M,
        )?;
        within("gripper.speed_m_per_s", &[self.speed_m_per_s], 0.0, 0.2)?;
        within(
            "gripper.force_n",
            &[self.force_n],
            0.0,
            crate::motion::MAX_GRASP_FORCE_N,
        )?;
        within(
            "gripper.epsilon_m",
            &[self.epsilon_inner_m, self.epsilon_outer_m],
            0.0,
            0.08,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arm_state_rejects_nan_unknown_flags_and_bad_bools() {
        let mut s = ArmState {
            q: [0.0, -0.78, 0.0, -2.36, 0.0, 1.57, 0.78],
            control_command_success_rate: 1.0,
            ..Default::default()
        };
        assert!(s.validate().is_ok());
        s.dq[6] = f64::NAN;
        assert_eq!(
            s.validate(),
            Err(Rejection::NonFinite {
                field: "arm.dq",
                index: 6
            })
        );
        s.dq[6] = 0.0;
        s.error_flags = 1 << 20;
        assert!(matches!(
            s.validate(),
            Err(Rejection::UnknownCode {
                field: "arm.error_flags",
                ..
            })
        ));
        s.error_flags = error_flags::COLLISION;
        s.grasped = GRASP_UNHEARD;
        assert_eq!(s.validate(), Ok(()));
        s.grasped = 3;
        assert!(matches!(
            s.validate(),
            Err(Rejection::UnknownCode {
                field: "arm.grasped",
                ..
            })
        ));
    }

    #[test]
    fn arm_state_rejects_implausible_positions_velocities_and_torques() {
        let ok = ArmState {
            q: [0.0, -0.78, 0.0, -2.36, 0.0, 1.57, 0.78],
            control_command_success_rate: 1.0,
            ..Default::default()
        };
        assert!(ok.validate().is_ok());
        let mut s = ok;
        s.q[3] = 0.5; // joint 4 cannot bend this way
        assert!(matches!(
            s.validate(),
            Err(Rejection::OutOfRange {
                field: "arm.q",
                index: 3,
                ..
            })
        ));
        let mut s = ok;
        s.dq[1] = 1e300;
        assert!(matches!(
            s.validate(),
            Err(Rejection::OutOfRange {
                field: "arm.dq",
                index: 1,
                ..
            })
        ));
        s.dq[1] = 1.5 * 2.175; // at the margin: still a state
        assert!(s.validate().is_ok());
        let mut s = ok;
        s.tau_commanded[6] = -25.0;
        assert!(matches!(
            s.validate(),
            Err(Rejection::OutOfRange {
                field: "arm.tau_commanded",
                index: 6,
                ..
            })
        ));
    }

    #[test]
    fn gripper_command_checks_action_and_ranges() {
        let mut g = GripperCommand::default();
        assert!(g.validate().is_ok());
        g.action = 0;
        assert!(g.validate().is_err());
        g.action = GripperAction::Grasp as u8;
        g.force_n = 500.0;
        assert!(matches!(
            g.validate(),
            Err(Rejection::OutOfRange {
                field: "gripper.force_n",
                ..
            })
        ));
    }
}
