//! Stopping: planning the deceleration, queuing what comes after a preemption, and deciding
//! when the arm is at rest.

use super::events::{Event, Events};
use super::{
    ControlStateMachine, REST_CYCLES, REST_TIMEOUT_S, REST_VELOCITY_RAD_PER_S, Setpoint,
    gripper_stop,
};
use crate::motion::StopProfile;
use robot_model::DOF;
use shm_types::{ArmState, ControllerMode};

impl ControlStateMachine {
    pub(super) fn stop(&mut self, events: &mut Events) {
        if let Some(m) = self.queued.take() {
            let _ = events.push(Event::Preempted {
                request_id: m.request_id,
            });
            self.retire(m);
        }
        match self.setpoint.take() {
            Some(Setpoint::Plan(r)) => {
                let d = self.desired;
                let profile = StopProfile::plan(&d.q, &d.dq, &d.ddq, &self.limits.stop);
                let _ = events.push(Event::Stopping {
                    rest: profile.rest(),
                });
                if r.fingers_moving() {
                    let _ = events.push(gripper_stop(r.request_id()));
                }
                self.still_cycles = 0;
                let _ = events.push(Event::Preempted {
                    request_id: r.request_id(),
                });
                self.retire(r.motion);
                self.stop_deadline_s = profile.duration_s() + REST_TIMEOUT_S;
                self.setpoint = Some(Setpoint::Stop { profile, t_s: 0.0 });
                self.stopping_s = Some(0.0);
                if self.fault.is_none() {
                    self.set_mode(ControllerMode::Stopping, events);
                }
            }
            Some(Setpoint::Stop { profile, t_s }) => {
                if self.stopping_s.is_none() {
                    self.still_cycles = 0;
                    self.stopping_s = Some(0.0);
                    self.stop_deadline_s = profile.duration_s() - t_s + REST_TIMEOUT_S;
                }
                self.setpoint = Some(Setpoint::Stop { profile, t_s });
            }
            Some(hold @ Setpoint::Hold(_)) => {
                self.setpoint = Some(hold);
                if self.fault.is_none() {
                    self.set_mode(self.held_mode(), events);
                }
                let at = self.desired.q;
                let _ = events.push(Event::Stopped {
                    stop_s: 0.0,
                    at,
                    settled: true,
                });
            }
            None => {
                // Not commanding (the arm braked itself, or none yet): done once the arm is seen
                // at rest.
                if self.stopping_s.is_none() {
                    self.still_cycles = 0;
                    self.stopping_s = Some(0.0);
                    self.stop_deadline_s = REST_TIMEOUT_S;
                }
            }
        }
    }

    /// A stop waiting for rest: done once the setpoint holds (or the arm braked itself) and the
    /// arm has stayed below the rest velocity for [`REST_CYCLES`]; given up (not settled) a
    /// second after the stop's profile.
    pub(super) fn track_stop(&mut self, dt_s: f64, state: &ArmState, events: &mut Events) {
        let Some(s) = self.stopping_s.as_mut() else {
            return;
        };
        *s += dt_s;
        let held = matches!(self.setpoint, Some(Setpoint::Hold(_)) | None);
        let still = held && state.dq.iter().all(|v| v.abs() <= REST_VELOCITY_RAD_PER_S);
        self.still_cycles = if still { self.still_cycles + 1 } else { 0 };
        let settled = self.still_cycles >= REST_CYCLES;
        if held && (settled || *s > self.stop_deadline_s) {
            let stop_s = *s;
            self.stopping_s = None;
            let _ = events.push(Event::Stopped {
                stop_s,
                at: self.desired.q,
                settled,
            });
        }
    }

    /// Ends a stop waiting for rest without watching the arm settle (`settled` says whether it
    /// is known to be at rest).
    pub(super) fn end_stop(&mut self, at: [f64; DOF], settled: bool, events: &mut Events) {
        if let Some(stop_s) = self.stopping_s.take() {
            let _ = events.push(Event::Stopped {
                stop_s,
                at,
                settled,
            });
        }
    }
}
