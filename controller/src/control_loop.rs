//! One controller cycle: arm state in, torque command out, plus the hold target and the motion
//! requests that move it.

use crate::JointImpedance;
use crate::model::{ArmDynamics, ModelError, panda};
use igrasp_config::Config;
use shm_types::{ArmState, FailureReason, MotionKind, MotionRequest, N_JOINTS, TorqueCommand};

/// What became of a motion request.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionOutcome {
    /// The request.
    pub request_id: u64,
    /// `None` when done, the reason when it failed.
    pub failure: Option<FailureReason>,
    /// Human-readable detail.
    pub detail: &'static str,
}

/// The controller's per-cycle state machine.
#[derive(Debug, Clone)]
pub struct ControlLoop {
    law: JointImpedance,
    model: ArmDynamics,
    /// Joint positions held, rad; set from the first state received.
    hold_q: Option<[f64; N_JOINTS]>,
}

impl ControlLoop {
    /// A loop with the configured gains and the project's Panda model.
    pub fn new(config: &Config) -> Result<Self, ModelError> {
        Ok(Self {
            law: JointImpedance::new(config),
            model: ArmDynamics::new(panda()?),
            hold_q: None,
        })
    }

    /// The torque command answering `state`. Allocation-free.
    pub fn process(&mut self, state: &ArmState) -> TorqueCommand {
        let q_d = *self.hold_q.get_or_insert(state.q);
        let coriolis = self.model.coriolis(&state.q, &state.dq);
        let tau = self
            .law
            .process(&q_d, &state.q, &state.dq, &coriolis, &state.tau_commanded);
        TorqueCommand {
            state_seq: state.seq,
            published_ns: 0,
            tau,
        }
    }

    /// The joint positions being held, rad.
    pub fn hold_q(&self) -> Option<[f64; N_JOINTS]> {
        self.hold_q
    }

    /// Handles a motion request. Stop holds the current position; motions that need the
    /// trajectory generator are refused until it exists.
    pub fn request(
        &mut self,
        request: &MotionRequest,
        last_state: Option<&ArmState>,
    ) -> MotionOutcome {
        let request_id = request.request_id;
        match request.kind() {
            Ok(MotionKind::Stop) => {
                if let Some(state) = last_state {
                    self.hold_q = Some(state.q);
                }
                MotionOutcome {
                    request_id,
                    failure: None,
                    detail: "holding",
                }
            }
            Ok(_) => MotionOutcome {
                request_id,
                failure: Some(FailureReason::Rejected),
                detail: "trajectory generation is not available in this build",
            },
            Err(_) => MotionOutcome {
                request_id,
                failure: Some(FailureReason::Rejected),
                detail: "unknown motion kind",
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holds_the_first_state_and_answers_its_seq() {
        let mut c = ControlLoop::new(&Config::defaults().unwrap()).unwrap();
        let mut s = ArmState {
            seq: 7,
            q: [0.1; 7],
            ..Default::default()
        };
        assert_eq!(c.process(&s).tau, [0.0; 7]);
        s.seq = 8;
        s.q[0] = 0.0999;
        let cmd = c.process(&s);
        assert_eq!(cmd.state_seq, 8);
        assert!(cmd.tau[0] > 0.0, "pulls joint 1 back to the hold position");
        assert_eq!(c.hold_q(), Some([0.1; 7]));
    }

    #[test]
    fn stop_rehomes_the_hold_and_other_motions_are_refused() {
        let mut c = ControlLoop::new(&Config::defaults().unwrap()).unwrap();
        let s = ArmState {
            q: [0.2; 7],
            ..Default::default()
        };
        let stop = MotionRequest {
            request_id: 3,
            kind: MotionKind::Stop as u8,
            ..Default::default()
        };
        assert_eq!(c.request(&stop, Some(&s)).failure, None);
        assert_eq!(c.hold_q(), Some([0.2; 7]));
        let grasp = MotionRequest {
            request_id: 4,
            kind: MotionKind::Grasp as u8,
            ..Default::default()
        };
        assert_eq!(
            c.request(&grasp, Some(&s)).failure,
            Some(FailureReason::Rejected)
        );
    }
}
