//! One controller cycle: arm state in, torque command out. Between motions the loop holds a
//! configuration; during one it tracks the motion's samples with the joint-impedance law.
//! Planning happens elsewhere ([`crate::planning`]); this type only executes finished plans, so
//! a cycle allocates nothing.

use crate::JointImpedance;
use crate::model::{ArmDynamics, ModelError, panda};
use crate::motion::Task;
use igrasp_config::Config;
use shm_types::{ArmState, LatencyTrail, N_JOINTS, TorqueCommand};

/// A planned motion ready to run.
#[derive(Debug, Clone)]
pub struct Motion {
    /// The request it answers.
    pub request_id: u64,
    /// The plan.
    pub task: Task,
    /// The request's pipeline stamps.
    pub trail: LatencyTrail,
}

/// Something that happened during a cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ControlEvent {
    /// The motion's first sample was commanded.
    Started {
        /// The request.
        request_id: u64,
    },
    /// A gripper segment began: close to `width_m` with `force_n`.
    Gripper {
        /// The request.
        request_id: u64,
        /// Finger distance, m.
        width_m: f64,
        /// Force, N.
        force_n: f64,
    },
    /// The motion ended at its goal; the loop holds there.
    Finished {
        /// The request.
        request_id: u64,
    },
    /// The plan ended but the arm did not settle at its goal within [`SETTLE_TIMEOUT_S`]
    /// (blocked, faulted, or not following); the loop holds the goal.
    NotReached {
        /// The request.
        request_id: u64,
        /// Largest joint error at the time-out, rad.
        error_rad: f64,
    },
}

/// How close every joint must come to the goal for a motion to count as finished, rad.
pub const SETTLE_TOLERANCE_RAD: f64 = 0.01;
/// How long after the plan ends the arm may take to settle, s.
pub const SETTLE_TIMEOUT_S: f64 = 2.0;

struct Running {
    motion: Motion,
    started_ns: Option<u64>,
    in_gripper: bool,
}

/// The controller's per-cycle state machine.
pub struct ControlLoop {
    law: JointImpedance,
    model: ArmDynamics,
    /// Joint positions held between motions, rad; the first state's until a motion ends.
    hold_q: Option<[f64; N_JOINTS]>,
    running: Option<Running>,
    retired: Option<Motion>,
}

impl ControlLoop {
    /// A loop with the configured gains and the project's Panda model.
    pub fn new(config: &Config) -> Result<Self, ModelError> {
        Ok(Self {
            law: JointImpedance::new(config),
            model: ArmDynamics::new(panda()?),
            hold_q: None,
            running: None,
            retired: None,
        })
    }

    /// Starts `motion` at the next cycle; returns the motion it preempts, if any.
    pub fn start(&mut self, motion: Motion) -> Option<Motion> {
        self.running
            .replace(Running {
                motion,
                started_ns: None,
                in_gripper: false,
            })
            .map(|r| r.motion)
    }

    /// Stops the running motion (holding where the arm is), returning it.
    pub fn stop(&mut self, last_state: Option<&ArmState>) -> Option<Motion> {
        if let Some(s) = last_state {
            self.hold_q = Some(s.q);
        }
        self.running.take().map(|r| r.motion)
    }

    /// A finished motion, for the caller to drop off the control path (freeing is not free).
    pub fn take_retired(&mut self) -> Option<Motion> {
        self.retired.take()
    }

    /// The request id of the running motion.
    pub fn running(&self) -> Option<u64> {
        self.running.as_ref().map(|r| r.motion.request_id)
    }

    /// The torque command answering `state`, and what happened. Allocation-free.
    pub fn process(&mut self, state: &ArmState) -> (TorqueCommand, Option<ControlEvent>) {
        let hold = *self.hold_q.get_or_insert(state.q);
        let (mut q_d, mut event) = (hold, None);
        if let Some(r) = self.running.as_mut() {
            let request_id = r.motion.request_id;
            let started = *r.started_ns.get_or_insert_with(|| {
                event = Some(ControlEvent::Started { request_id });
                state.robot_time_ns
            });
            let sample = r
                .motion
                .task
                .sample(state.robot_time_ns.saturating_sub(started) as f64 * 1e-9);
            q_d = sample.joints.q;
            match sample.gripper {
                Some((width_m, force_n)) if !r.in_gripper => {
                    r.in_gripper = true;
                    event = Some(ControlEvent::Gripper {
                        request_id,
                        width_m,
                        force_n,
                    });
                }
                Some(_) => {}
                None => r.in_gripper = false,
            }
            if sample.done {
                let error_rad = (0..N_JOINTS)
                    .map(|i| (state.q[i] - sample.joints.q[i]).abs())
                    .fold(0.0, f64::max);
                let late = state.robot_time_ns.saturating_sub(started) as f64 * 1e-9
                    > r.motion.task.duration_s() + SETTLE_TIMEOUT_S;
                if error_rad <= SETTLE_TOLERANCE_RAD || late {
                    self.hold_q = Some(sample.joints.q);
                    self.retired = self.running.take().map(|r| r.motion);
                    event = Some(if error_rad > SETTLE_TOLERANCE_RAD {
                        ControlEvent::NotReached {
                            request_id,
                            error_rad,
                        }
                    } else {
                        ControlEvent::Finished { request_id }
                    });
                }
            }
        }
        let coriolis = self.model.coriolis(&state.q, &state.dq);
        let tau = self
            .law
            .process(&q_d, &state.q, &state.dq, &coriolis, &state.tau_commanded);
        (
            TorqueCommand {
                state_seq: state.seq,
                published_ns: 0,
                tau,
            },
            event,
        )
    }

    /// The configuration held between motions, rad.
    pub fn hold_q(&self) -> Option<[f64; N_JOINTS]> {
        self.hold_q
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::{JointLimits, TaskPlanner};

    fn motion(from: &[f64; N_JOINTS], to: &[f64; N_JOINTS]) -> Motion {
        let config = Config::defaults().unwrap();
        let chain = panda().unwrap();
        let planner = TaskPlanner {
            chain: &chain,
            joints: JointLimits::from_config(&config.robot, 0.5),
            cartesian: crate::motion::CartesianLimits::panda(0.5),
            home: config.robot.home_q_rad,
            dt_s: 1e-3,
            ik: Default::default(),
        };
        Motion {
            request_id: 9,
            task: planner.move_to(from, to).unwrap(),
            trail: LatencyTrail::default(),
        }
    }

    #[test]
    fn holds_the_first_state_and_answers_its_seq() {
        let mut c = ControlLoop::new(&Config::defaults().unwrap()).unwrap();
        let mut s = ArmState {
            seq: 7,
            q: [0.1, -0.5, 0.0, -2.0, 0.0, 1.5, 0.7],
            ..Default::default()
        };
        let q0 = s.q;
        assert_eq!(c.process(&s).0.tau, [0.0; 7]);
        s.seq = 8;
        s.q[0] -= 1e-4;
        let (cmd, event) = c.process(&s);
        assert_eq!((cmd.state_seq, event), (8, None));
        assert!(cmd.tau[0] > 0.0, "pulls joint 1 back to the hold position");
        assert_eq!(c.hold_q(), Some(q0));
    }

    #[test]
    fn runs_a_motion_to_its_goal_and_then_holds_it() {
        let config = Config::defaults().unwrap();
        let mut c = ControlLoop::new(&config).unwrap();
        let home = config.robot.home_q_rad;
        let mut goal = home;
        goal[0] += 0.3;
        let mut s = ArmState {
            q: home,
            ..Default::default()
        };
        c.process(&s);
        assert!(c.start(motion(&home, &goal)).is_none());
        let mut events = Vec::new();
        for k in 1..5000u64 {
            s.seq = k;
            s.robot_time_ns = k * 1_000_000;
            if let (_, Some(e)) = c.process(&s) {
                events.push(e);
            }
            // An arm that has followed the plan by the time it ends.
            if k > 100 {
                s.q = goal;
            }
        }
        assert_eq!(
            events,
            [
                ControlEvent::Started { request_id: 9 },
                ControlEvent::Finished { request_id: 9 }
            ]
        );
        assert_eq!(c.hold_q(), Some(goal));
        assert!(c.running().is_none() && c.take_retired().is_some() && c.take_retired().is_none());
    }

    #[test]
    fn an_arm_that_does_not_follow_is_reported() {
        let config = Config::defaults().unwrap();
        let mut c = ControlLoop::new(&config).unwrap();
        let home = config.robot.home_q_rad;
        let mut goal = home;
        goal[3] += 0.2;
        let mut s = ArmState {
            q: home,
            ..Default::default()
        };
        c.process(&s);
        c.start(motion(&home, &goal));
        let mut last = None;
        for k in 1..10_000u64 {
            s.seq = k;
            s.robot_time_ns = k * 1_000_000;
            if let (_, Some(e)) = c.process(&s) {
                last = Some(e);
            }
        }
        assert!(
            matches!(last, Some(ControlEvent::NotReached { request_id: 9, error_rad }) if (error_rad - 0.2).abs() < 1e-9),
            "{last:?}"
        );
    }
}
