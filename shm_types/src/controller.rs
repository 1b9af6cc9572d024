//! The controller's own state, its stop channel and the arm's recovery request: what an operator
//! and the planner see of the controller's state machine, and the two messages that must never
//! be lost.

use crate::arm::N_JOINTS;
use crate::latency::LatencyTrail;
use crate::text::Text;
use crate::validate::{Rejection, Validate, finite, within};
use crate::wire_code::WireCode;
use iceoryx2::prelude::ZeroCopySend;

crate::wire_code! {
    /// Where the controller's state machine is.
    pub enum ControllerMode {
        /// No arm state yet, or the arm has braked itself and is not commanded.
        Idle = 1,
        /// Holding a configuration.
        Holding = 2,
        /// Executing a motion.
        Moving = 3,
        /// Decelerating to rest after a stop.
        Stopping = 4,
        /// Latched in a fault until an explicit recovery.
        Fault = 5,
        /// Held where an operator's stop brought it to rest; every motion is refused until an
        /// explicit resume ([`crate::MotionKind::Resume`]).
        Stopped = 6,
    }
}

crate::wire_code! {
    /// Why the controller faulted.
    pub enum FaultCode {
        /// No fault.
        None = 0,
        /// The arm raised a reflex ([`crate::error_flags`] in `arm_error_flags`).
        ArmReflex = 1,
        /// The arm's sequence number or clock went backwards: the arm restarted.
        ArmRestarted = 2,
        /// The arm's sequence number jumped by more than the robot tolerates.
        StateGap = 3,
        /// No arm state arrived for the configured time-out.
        ArmLost = 4,
        /// The arm sent a state that failed validation.
        InvalidState = 5,
        /// The control law produced a torque that is not finite or not within the limits.
        BadCommand = 6,
        /// A joint lagged its desired position by more than the configured bound.
        FollowingError = 7,
        /// The external torque on a joint exceeded its threshold (a collision).
        ExternalTorque = 8,
        /// Too few of the last 100 commands reached the robot in time.
        CommandLoss = 9,
        /// The controller's own control thread published nothing for over 100 ms (it hangs,
        /// or a call to the robot blocks it).
        ControlThreadStalled = 10,
        /// A call to the robot or the hand got no answer within its deadline; `detail` names
        /// the call. The connection was dropped.
        RobotNotAnswering = 11,
    }
}

impl FaultCode {
    /// A short lower-case name ("following_error"), for logs and JSON.
    pub fn name(self) -> &'static str {
        match self {
            FaultCode::None => "none",
            FaultCode::ArmReflex => "arm_reflex",
            FaultCode::ArmRestarted => "arm_restarted",
            FaultCode::StateGap => "state_gap",
            FaultCode::ArmLost => "arm_lost",
            FaultCode::InvalidState => "invalid_state",
            FaultCode::BadCommand => "bad_command",
            FaultCode::FollowingError => "following_error",
            FaultCode::ExternalTorque => "external_torque",
            FaultCode::CommandLoss => "command_loss",
            FaultCode::ControlThreadStalled => "control_thread_stalled",
            FaultCode::RobotNotAnswering => "robot_not_answering",
        }
    }
}

impl ControllerMode {
    /// A short lower-case name ("holding"), for logs and JSON.
    pub fn name(self) -> &'static str {
        match self {
            ControllerMode::Idle => "idle",
            ControllerMode::Holding => "holding",
            ControllerMode::Moving => "moving",
            ControllerMode::Stopping => "stopping",
            ControllerMode::Fault => "fault",
            ControllerMode::Stopped => "stopped",
        }
    }
}

/// The controller's state, published a few times a second and on every change of mode.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("igrasp.ControllerState.v2")]
#[repr(C)]
pub struct ControllerState {
    /// When published, CLOCK_MONOTONIC ns.
    pub stamp_ns: u64,
    /// When the control thread itself last reported (the snapshot this state shows),
    /// CLOCK_MONOTONIC ns: `stamp_ns - control_stamp_ns` is how stale the rest of it is.
    pub control_stamp_ns: u64,
    /// Sequence number of the newest arm state the controller processed.
    pub arm_seq: u64,
    /// The request being executed, 0 when none.
    pub request_id: u64,
    /// Measured joint positions, rad.
    pub q_rad: [f64; N_JOINTS],
    /// Desired joint positions, rad.
    pub q_desired_rad: [f64; N_JOINTS],
    /// TCP position in the base frame at the measured q, m.
    pub tcp_in_base_m: [f64; 3],
    /// Gripper finger distance, m.
    pub gripper_width_m: f64,
    /// The measured quantity that tripped the fault (rad, Nm or ms; 0 when none).
    pub fault_value: f64,
    /// Arm states lost in gaps the robot tolerates, since start.
    pub lost_states: u64,
    /// Arm states rejected by validation, since start.
    pub rejected_states: u64,
    /// The arm's [`crate::error_flags`] in the newest state.
    pub arm_error_flags: u32,
    /// A [`ControllerMode`] code.
    pub mode: u8,
    /// A [`FaultCode`] code.
    pub fault: u8,
    /// Joint concerned by the fault, 1-based; 0 when none.
    pub fault_joint: u8,
    /// 1 while the gripper holds an object, else 0.
    pub grasped: u8,
    /// What the fault was, in words ("joint 4 lagged 0.12 rad behind its setpoint").
    pub detail: Text,
    /// 1 while an operator's stop is in force (also under a fault), until a resume; else 0.
    pub stopped: u8,
    /// Zero; keeps the layout free of implicit padding.
    pub reserved: [u8; 7],
}

impl Default for ControllerState {
    fn default() -> Self {
        Self {
            stamp_ns: 0,
            control_stamp_ns: 0,
            arm_seq: 0,
            request_id: 0,
            q_rad: [0.0; N_JOINTS],
            q_desired_rad: [0.0; N_JOINTS],
            tcp_in_base_m: [0.0; 3],
            gripper_width_m: 0.0,
            fault_value: 0.0,
            lost_states: 0,
            rejected_states: 0,
            arm_error_flags: 0,
            mode: ControllerMode::Idle as u8,
            fault: FaultCode::None as u8,
            fault_joint: 0,
            grasped: 0,
            detail: Text::default(),
            stopped: 0,
            reserved: [0; 7],
        }
    }
}

impl ControllerState {
    /// The mode.
    pub fn mode(&self) -> Result<ControllerMode, Rejection> {
        ControllerMode::decode("controller.mode", self.mode)
    }

    /// The fault.
    pub fn fault(&self) -> Result<FaultCode, Rejection> {
        FaultCode::decode("controller.fault", self.fault)
    }
}

impl Validate for ControllerState {
    fn validate(&self) -> Result<(), Rejection> {
        self.mode()?;
        self.fault()?;
        finite("controller.q_rad", &self.q_rad)?;
        finite("controller.q_desired_rad", &self.q_desired_rad)?;
        finite("controller.tcp_in_base_m", &self.tcp_in_base_m)?;
        within(
            "controller.gripper_width_m",
            &[self.gripper_width_m],
            0.0,
            0.1,
        )?;
        finite("controller.fault_value", &[self.fault_value])?;
        crate::validate::count(
            "controller.fault_joint",
            u64::from(self.fault_joint),
            N_JOINTS,
        )?;
        for (field, flag) in [
            ("controller.grasped", self.grasped),
            ("controller.stopped", self.stopped),
        ] {
            if flag > 1 {
                return Err(Rejection::UnknownCode {
                    field,
                    value: u32::from(flag),
                });
            }
        }
        self.detail.checked("controller.detail").map(drop)
    }
}

/// Stop the arm: cancel every queued and running motion, decelerate to rest and stay there, every
/// motion refused, until an explicit resume ([`crate::MotionKind::Resume`]). Travels on its own
/// service, which never drops a sample (a full buffer makes the sender wait, then fail).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("igrasp.StopRequest.v1")]
#[repr(C)]
pub struct StopRequest {
    /// Identifier, unique per run; the controller's status refers to it.
    pub request_id: u64,
    /// When sent, CLOCK_MONOTONIC ns.
    pub stamp_ns: u64,
    /// Pipeline stamps.
    pub trail: LatencyTrail,
}

impl Validate for StopRequest {
    fn validate(&self) -> Result<(), Rejection> {
        Ok(())
    }
}

/// Clear the arm's latched reflex (libfranka's automatic error recovery). Sent by the controller
/// only on an operator's explicit recovery request.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("igrasp.ArmRecovery.v1")]
#[repr(C)]
pub struct ArmRecovery {
    /// Identifier, unique per run.
    pub command_id: u64,
    /// When sent, CLOCK_MONOTONIC ns.
    pub stamp_ns: u64,
}

impl Validate for ArmRecovery {
    fn validate(&self) -> Result<(), Rejection> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn controller_state_checks_codes_and_the_joint_index() {
        let mut s = ControllerState::default();
        assert!(s.validate().is_ok());
        s.fault = 42;
        assert!(matches!(
            s.validate(),
            Err(Rejection::UnknownCode {
                field: "controller.fault",
                ..
            })
        ));
        s.fault = FaultCode::FollowingError as u8;
        s.fault_joint = 8;
        assert!(s.validate().is_err());
        s.fault_joint = 7;
        assert!(s.validate().is_ok());
        s.q_desired_rad[2] = f64::NAN;
        assert!(matches!(s.validate(), Err(Rejection::NonFinite { .. })));
    }

    #[test]
    fn names_are_distinct() {
        let mut names: Vec<_> = FaultCode::ALL.iter().map(|f| f.name()).collect();
        names.extend(ControllerMode::ALL.iter().map(|m| m.name()));
        let n = names.len();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), n);
    }
}
