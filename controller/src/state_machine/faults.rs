//! Faults: raising one (latched; the first wins), the monitors that raise them, and leaving
//! one through a recovery.

use super::events::{Event, Events, FaultRecord, Refusal};
use super::{ControlStateMachine, Setpoint, gripper_stop, largest};
use crate::motion::StopProfile;
use crate::robot_call::RobotCall;
use robot_model::{DOF, PANDA};
use shm_types::{ArmState, ControllerMode, FaultCode, Rejection};

impl ControlStateMachine {
    /// Latches `fault` (the first one wins), cancels the running motion, and either brakes from
    /// the measured state or stops commanding: when the arm has braked itself, or when the
    /// commands do not reach it (a stop profile needs them; the robot's own control does not,
    /// and over FCI it takes the arm at once, while a fake arm over shared memory brakes on its
    /// communication reflex).
    pub(super) fn raise(
        &mut self,
        fault: FaultRecord,
        state: Option<&ArmState>,
        events: &mut Events,
    ) {
        if self.fault.is_some() {
            return;
        }
        self.fault = Some(fault);
        self.faults_raised += 1;
        if let Some(m) = self.queued.take() {
            let why = Refusal::InFault(fault.code);
            let _ = events.push(Event::Refused {
                request_id: m.request_id,
                why,
            });
            self.retire(m);
        }
        let (aborted, fingers_moving) = match self.setpoint.take() {
            Some(Setpoint::Plan(r)) => {
                let id = r.request_id();
                let moving = r.fingers_moving();
                self.retire(r.motion);
                (Some(id), moving)
            }
            _ => (None, false),
        };
        self.law.reset();
        self.observer.reset();
        // Commands that do not reach the arm cannot brake it: the robot's own stop does.
        let uncommanded = match fault.code {
            FaultCode::ArmLost | FaultCode::CommandLoss | FaultCode::ControlThreadStalled => true,
            // A hand that does not answer leaves the arm's link healthy: it brakes.
            FaultCode::RobotNotAnswering => !fault.call.is_some_and(RobotCall::to_hand),
            _ => false,
        };
        self.setpoint = match state {
            Some(s) if s.error_flags == 0 && !uncommanded => {
                // Brake from where the arm is and how it moves; an implausible state (the stop
                // would exceed the limits) is held where it is instead.
                let stop = &self.limits.stop;
                let a0: [f64; DOF] =
                    core::array::from_fn(|i| self.measured_ddq[i].clamp(-stop.ddq[i], stop.ddq[i]));
                let profile = StopProfile::plan(&s.q, &s.dq, &a0, stop);
                if profile.within_limits() {
                    Some(Setpoint::Stop { profile, t_s: 0.0 })
                } else {
                    self.hold_compliant_after_contact();
                    Some(Setpoint::Hold(s.q))
                }
            }
            _ => None,
        };
        if let Some(request_id) = aborted.filter(|_| fingers_moving) {
            // Fingers still opening or closing stop where they are; a hand that holds an object
            // keeps holding it (a Franka Hand's stop would release the grasp).
            let _ = events.push(gripper_stop(request_id));
        }
        let raised = self.faults_raised;
        let _ = events.push(Event::Faulted {
            fault,
            aborted,
            raised,
        });
        let cut = uncommanded && fault.code != FaultCode::CommandLoss;
        if state.is_none() || cut {
            // The arm cannot be heard (or its connection was cut): whether it is at rest is
            // unknown.
            self.end_stop(self.desired.q, false, events);
        }
        self.set_mode(ControllerMode::Fault, events);
    }

    /// No state has arrived for `silence_ns` (host time): past the time-out, the arm is lost.
    pub fn on_silence(&mut self, silence_ns: u64) -> Events {
        let mut events = Events::new();
        if self.last.is_some() && silence_ns > self.limits.arm_lost_ns {
            let mut f = FaultRecord::plain(FaultCode::ArmLost);
            f.value = silence_ns as f64 * 1e-6;
            f.limit = self.limits.arm_lost_ns as f64 * 1e-6;
            self.raise(f, None, &mut events);
        }
        events
    }

    /// A state arrived that failed validation: the arm cannot be trusted.
    pub fn on_invalid_state(&mut self, why: Rejection) -> Events {
        let mut events = Events::new();
        let mut f = FaultRecord::plain(FaultCode::InvalidState);
        f.rejection = Some(why);
        let last = self.last;
        self.raise(f, last.as_ref(), &mut events);
        events
    }

    /// Raises a following-error fault while commanding; true when it did.
    pub(super) fn following_error(&mut self, state: &ArmState, events: &mut Events) -> bool {
        if self.fault.is_some() || self.setpoint.is_none() {
            return false;
        }
        let l = &self.limits;
        let (joint, ratio) = largest(
            (0..DOF).map(|i| (self.desired.q[i] - state.q[i]).abs() / l.following_error_rad[i]),
        );
        if ratio <= 1.0 {
            return false;
        }
        let mut f = FaultRecord::plain(FaultCode::FollowingError);
        f.joint = joint as u8 + 1;
        f.value = (self.desired.q[joint] - state.q[joint]).abs();
        f.limit = l.following_error_rad[joint];
        self.raise(f, Some(state), events);
        true
    }

    /// Raises a command-loss fault when the robot's success window, filled by this controller's
    /// commands alone, shows fewer arriving than the configured minimum. Each lost command
    /// leaves the last torques applied; many of them turn the impedance law's damping into a
    /// delayed push that makes the arm oscillate, so the arm is left to the robot.
    /// Under an older fault (a stop or a hold on commands that do not arrive either) the arm is
    /// left to the robot the same way, and the older fault stays the one latched.
    pub(super) fn command_loss(&mut self, state: &ArmState, events: &mut Events) {
        let min = self.limits.min_command_success_rate;
        if self.setpoint.is_none()
            || self.commanded_in_a_row < PANDA.interface.command_success_window as u64
            || state.control_command_success_rate >= min
        {
            return;
        }
        if self.fault.is_some() {
            self.setpoint = None;
            self.law.reset();
            return;
        }
        let mut f = FaultRecord::plain(FaultCode::CommandLoss);
        (f.value, f.limit) = (state.control_command_success_rate, min);
        self.raise(f, Some(state), events);
    }

    /// The command is finite, within the torque limits and within one step of what the arm
    /// applied last.
    pub(super) fn check_command(
        &self,
        tau: &[f64; DOF],
        applied: &[f64; DOF],
        step_ns: u64,
    ) -> Option<FaultRecord> {
        let max_step = self.law.max_step_nm(step_ns) + 1e-9;
        let tau_max = self.law.tau_max();
        let bad = (0..DOF).find(|&i| {
            !tau[i].is_finite()
                || tau[i].abs() > tau_max[i]
                || (tau[i] - applied[i]).abs() > max_step
        })?;
        let mut f = FaultRecord::plain(FaultCode::BadCommand);
        f.joint = bad as u8 + 1;
        f.value = tau[bad];
        f.limit = tau_max[bad];
        Some(f)
    }

    pub(super) fn recover(&mut self, state: &ArmState, events: &mut Events) {
        let Some(request_id) = self.recovering.take() else {
            return;
        };
        self.fault = None;
        self.commanded_in_a_row = 0;
        self.law.reset();
        self.law.set_compliance(1.0);
        self.observer.reset();
        // The arm may have restarted: this state is the new baseline.
        self.continuity.reset();
        self.continuity.observe(state, self.limits.max_gap);
        self.setpoint = Some(Setpoint::Hold(state.q));
        let _ = events.push(Event::Recovered {
            request_id,
            at: state.q,
        });
        self.set_mode(self.held_mode(), events);
    }
}
