//! Motion requests from the planner to the controller, and their status.

use crate::latency::LatencyTrail;
use crate::pose::Pose;
use crate::text::Text;
use crate::validate::{Rejection, Validate, within};
use crate::wire_code::WireCode;
use iceoryx2::prelude::ZeroCopySend;

/// Widest gripper opening accepted in a request (finger distance), m. The Panda hand opens 0.08 m.
pub const MAX_GRIPPER_WIDTH_M: f64 = 0.08;
/// How far below an object's top a top-down grasp puts the TCP, m (at most half the object's
/// height): the hand's underside is 0.0234 m above the TCP (config/panda.urdf), so this keeps
/// it 9 mm above the top, room for the arm to overshoot the approach by a few millimetres.
/// Perception plans with it, and the hardware-in-the-loop runs that stand in for perception.
pub const GRASP_DEPTH_M: f64 = 0.014;
/// Largest grasp force accepted, N (the Panda hand's peak force).
pub const MAX_GRASP_FORCE_N: f64 = 140.0;

crate::wire_code! {
    /// What the arm is asked to do.
    pub enum MotionKind {
        /// Hold the TCP above `target_in_base` pointing down ("do you mean this one?").
        PointAt = 1,
        /// Open, pre-grasp, approach, close on an object `gripper_width_m` wide, check the
        /// grasp, lift, go to the drop pose.
        Grasp = 2,
        /// Go to the home (ready) pose.
        GoHome = 3,
        /// Stop the current motion and hold, refusing motions until a [`MotionKind::Resume`]
        /// (the stop service, [`crate::Topic::MotionStop`], is the one that cannot drop it).
        Stop = 4,
        /// Leave a latched fault: clear the arm's reflex if it has one, then hold where the
        /// arm is. The only request a faulted controller accepts.
        Recover = 5,
        /// Leave an operator's stop: motions are accepted again from the configuration held.
        /// The arm does not move.
        Resume = 6,
    }
}

/// A motion request.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("igrasp.MotionRequest.v1")]
#[repr(C)]
pub struct MotionRequest {
    /// Identifier, unique per run; the status refers to it.
    pub request_id: u64,
    /// Perception's id of the object concerned (0 when none).
    pub object_id: u64,
    /// PointAt: the object centre; Grasp: the TCP grasp pose; both in the base frame.
    pub target_in_base: Pose,
    /// Grasp: the object's width across the fingers, the finger distance the grasp must stop
    /// at (within 5 mm), m, in [0, 0.08].
    pub gripper_width_m: f64,
    /// Grasp force, N, in [0, 140].
    pub grasp_force_n: f64,
    /// Fraction of the robot's velocity, acceleration and jerk limits to use, in (0, 1].
    pub speed_fraction: f64,
    /// Pipeline stamps.
    pub trail: LatencyTrail,
    /// A [`MotionKind`] code.
    pub kind: u8,
    /// Zero; keeps the layout free of implicit padding.
    pub reserved: [u8; 7],
}

impl Default for MotionRequest {
    fn default() -> Self {
        Self {
            request_id: 0,
            object_id: 0,
            target_in_base: Pose::IDENTITY,
            gripper_width_m: 0.0,
            grasp_force_n: 0.0,
            speed_fraction: 0.5,
            trail: LatencyTrail::default(),
            kind: MotionKind::Stop as u8,
            reserved: [0; 7],
        }
    }
}

impl MotionRequest {
    /// The request's kind.
    pub fn kind(&self) -> Result<MotionKind, Rejection> {
        MotionKind::decode("motion.kind", self.kind)
    }
}

impl Validate for MotionRequest {
    fn validate(&self) -> Result<(), Rejection> {
        self.kind()?;
        self.target_in_base.check("motion.target_in_base")?;
        within(
            "motion.gripper_width_m",
            &[self.gripper_width_m],
            0.0,
            MAX_GRIPPER_WIDTH_M,
        )?;
        within(
            "motion.grasp_force_n",
            &[self.grasp_force_n],
            0.0,
            MAX_GRASP_FORCE_N,
        )?;
        within(
            "motion.speed_fraction",
            &[self.speed_fraction],
            f64::MIN_POSITIVE,
            1.0,
        )
    }
}

crate::wire_code! {
    /// Where a motion is.
    pub enum MotionState {
        /// Accepted and executing.
        Running = 1,
        /// Finished as requested.
        Done = 2,
        /// Ended without reaching its goal; `reason` says why.
        Failed = 3,
    }
}

crate::wire_code! {
    /// Why a motion failed.
    pub enum FailureReason {
        /// No failure.
        None = 0,
        /// No joint configuration reaches the pose within the limits.
        Unreachable = 1,
        /// A joint position, velocity or torque limit would have been violated.
        LimitViolation = 2,
        /// The planned path collides.
        Collision = 3,
        /// The gripper closed on nothing.
        GraspMissed = 4,
        /// Superseded by a newer request or a stop.
        Preempted = 5,
        /// The arm or the control loop reported an error, or the controller is in a fault and
        /// refuses motions until a recovery.
        ControllerFault = 6,
        /// The request itself was invalid, or the controller cannot accept it now (busy).
        Rejected = 7,
        /// The motion would take the TCP out of the configured workspace box.
        Workspace = 8,
        /// Cancelled by an operator's stop, or refused because a stop is in force (until a
        /// resume).
        Stopped = 9,
        /// The obstacles known are older than the configured `max_scene_age_s`: the plan waits
        /// for a fresh grounding.
        StaleScene = 10,
    }
}

/// Status of a motion request, published on every change.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("igrasp.MotionStatus.v1")]
#[repr(C)]
pub struct MotionStatus {
    /// The request this status is about.
    pub request_id: u64,
    /// When the status was published, CLOCK_MONOTONIC ns.
    pub stamp_ns: u64,
    /// Fraction of the motion's duration elapsed, in [0, 1].
    pub progress: f64,
    /// Pipeline stamps (copied from the request).
    pub trail: LatencyTrail,
    /// A [`MotionState`] code.
    pub state: u8,
    /// A [`FailureReason`] code.
    pub reason: u8,
    /// Zero; keeps the layout free of implicit padding.
    pub reserved: [u8; 6],
    /// Human-readable detail ("joint 4 at its lower limit").
    pub detail: Text,
}

impl Default for MotionStatus {
    fn default() -> Self {
        Self {
            request_id: 0,
            stamp_ns: 0,
            progress: 0.0,
            trail: LatencyTrail::default(),
            state: MotionState::Running as u8,
            reason: FailureReason::None as u8,
            reserved: [0; 6],
            detail: Text::default(),
        }
    }
}

impl MotionStatus {
    /// The state.
    pub fn state(&self) -> Result<MotionState, Rejection> {
        MotionState::decode("status.state", self.state)
    }

    /// The failure reason.
    pub fn reason(&self) -> Result<FailureReason, Rejection> {
        FailureReason::decode("status.reason", self.reason)
    }
}

impl Validate for MotionStatus {
    fn validate(&self) -> Result<(), Rejection> {
        self.state()?;
        self.reason()?;
        within("status.progress", &[self.progress], 0.0, 1.0)?;
        self.detail.checked("status.detail").map(drop)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_check_kind_and_ranges() {
        let mut r = MotionRequest {
            kind: MotionKind::Grasp as u8,
            gripper_width_m: 0.05,
            grasp_force_n: 60.0,
            ..Default::default()
        };
        assert!(r.validate().is_ok());
        r.gripper_width_m = 0.2;
        assert!(matches!(
            r.validate(),
            Err(Rejection::OutOfRange {
                field: "motion.gripper_width_m",
                ..
            })
        ));
        r.gripper_width_m = 0.05;
        r.speed_fraction = 0.0;
        assert!(matches!(
            r.validate(),
            Err(Rejection::OutOfRange {
                field: "motion.speed_fraction",
                ..
            })
        ));
        r.speed_fraction = 1.0;
        r.kind = 42;
        assert!(matches!(
            r.validate(),
            Err(Rejection::UnknownCode {
                field: "motion.kind",
                value: 42
            })
        ));
    }

    #[test]
    fn status_checks_codes() {
        let mut s = MotionStatus::default();
        assert!(s.validate().is_ok());
        s.reason = 99;
        assert!(matches!(
            s.validate(),
            Err(Rejection::UnknownCode {
                field: "status.reason",
                ..
            })
        ));
        s.reason = 0;
        s.progress = f64::NAN;
        assert!(matches!(s.validate(), Err(Rejection::NonFinite { .. })));
    }
}
