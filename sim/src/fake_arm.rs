//! A fake Panda that behaves like the real one at its 1 kHz interface (REFERENCE.md section 5):
//! it is the clock, publishes a state every cycle, applies the command that answers the previous
//! state, reuses the last torques when that command is missing, and stops with
//! `COMMUNICATION_CONSTRAINTS` after too many consecutive losses.

use crate::arm_model;
use controller::model::{ArmDynamics, ModelError, panda};
use igrasp_config::Config;
use shm_types::{ArmState, GripperAction, GripperCommand, N_JOINTS, TorqueCommand, error_flags};

/// Commands over which `control_command_success_rate` is averaged.
const SUCCESS_WINDOW: usize = 100;

/// Whether the arm is being controlled.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArmMode {
    /// Brakes on: holds position, waits for a first command.
    Idle,
    /// Applies torque commands.
    Controlled,
}

/// The fake arm's state machine; [`FakeArm::step`] is one 1 ms cycle, no I/O, no allocation.
#[derive(Debug, Clone)]
pub struct FakeArm {
    model: ArmDynamics,
    q: [f64; N_JOINTS],
    dq: [f64; N_JOINTS],
    tau: [f64; N_JOINTS],
    q_min: [f64; N_JOINTS],
    q_max: [f64; N_JOINTS],
    tau_max: [f64; N_JOINTS],
    dt_s: f64,
    seq: u64,
    mode: ArmMode,
    lost_in_a_row: u32,
    max_lost: u32,
    received: [bool; SUCCESS_WINDOW],
    flags: u32,
    /// Finger distance, m, and where it is going, m; moves at 0.1 m/s.
    gripper_width_m: f64,
    gripper_goal_m: f64,
    gripper_grasping: bool,
}

impl FakeArm {
    /// An idle arm at the home pose, with the project's Panda model.
    pub fn new(config: &Config) -> Result<Self, ModelError> {
        Ok(Self::with_model(config, ArmDynamics::new(panda()?)))
    }

    /// An idle arm at the home pose with `model`'s dynamics.
    pub fn with_model(config: &Config, model: ArmDynamics) -> Self {
        Self {
            model,
            q: config.robot.home_q_rad,
            dq: [0.0; N_JOINTS],
            tau: [0.0; N_JOINTS],
            q_min: config.robot.q_min_rad,
            q_max: config.robot.q_max_rad,
            tau_max: config.robot.tau_max_nm,
            dt_s: 1.0 / f64::from(config.controller.rate_hz),
            seq: 0,
            mode: ArmMode::Idle,
            lost_in_a_row: 0,
            max_lost: config.controller.max_lost_commands,
            received: [true; SUCCESS_WINDOW],
            flags: 0,
            gripper_width_m: 0.08,
            gripper_goal_m: 0.08,
            gripper_grasping: false,
        }
    }

    /// The current mode.
    pub fn mode(&self) -> ArmMode {
        self.mode
    }

    /// The state to publish now (before any command for it has arrived).
    pub fn state(&self) -> ArmState {
        let ok = self.received.iter().filter(|r| **r).count();
        ArmState {
            seq: self.seq,
            robot_time_ns: (self.seq as f64 * self.dt_s * 1e9).round() as u64,
            published_ns: 0,
            q: self.q,
            dq: self.dq,
            tau_measured: self.tau,
            tau_commanded: self.tau,
            gripper_width_m: self.gripper_width_m,
            control_command_success_rate: ok as f64 / SUCCESS_WINDOW as f64,
            error_flags: self.flags,
            grasped: u8::from(self.gripper_grasping && self.gripper_width_m == self.gripper_goal_m),
            reserved: [0; 3],
        }
    }

    /// One cycle: takes the newest command received since the last state (if any), integrates
    /// 1 ms, and returns the next state.
    pub fn step(&mut self, command: Option<&TorqueCommand>) -> ArmState {
        let on_time = command.filter(|c| c.state_seq == self.seq);
        match (self.mode, on_time) {
            (ArmMode::Idle, Some(c)) => {
                self.mode = ArmMode::Controlled;
                self.flags = 0;
                self.apply(c);
            }
            (ArmMode::Idle, None) => {}
            (ArmMode::Controlled, Some(c)) => self.apply(c),
            (ArmMode::Controlled, None) => self.lose(),
        }
        match self.mode {
            ArmMode::Controlled => {
                if !arm_model::step(&self.model, &mut self.q, &mut self.dq, &self.tau, self.dt_s) {
                    self.dq = [0.0; N_JOINTS];
                }
            }
            ArmMode::Idle => self.dq = [0.0; N_JOINTS],
        }
        self.enforce_position_limits();
        let step = 0.1 * self.dt_s;
        self.gripper_width_m += (self.gripper_goal_m - self.gripper_width_m).clamp(-step, step);
        self.seq += 1;
        self.state()
    }

    /// Moves the fingers towards `command.width_m` (a grasp holds there, as if on an object of
    /// that width).
    pub fn command_gripper(&mut self, command: &GripperCommand) {
        self.gripper_goal_m = command.width_m.clamp(0.0, 0.08);
        self.gripper_grasping = command.action == GripperAction::Grasp as u8;
    }

    fn apply(&mut self, command: &TorqueCommand) {
        self.lost_in_a_row = 0;
        self.record(true);
        for i in 0..N_JOINTS {
            if command.tau[i].abs() > self.tau_max[i] {
                self.flags |= error_flags::TORQUE_LIMIT;
            }
            self.tau[i] = command.tau[i].clamp(-self.tau_max[i], self.tau_max[i]);
        }
    }

    /// A missing command: the last torques stay applied, as on the real robot.
    fn lose(&mut self) {
        self.lost_in_a_row += 1;
        self.record(false);
        if self.lost_in_a_row > self.max_lost {
            self.mode = ArmMode::Idle;
            self.flags |= error_flags::COMMUNICATION_CONSTRAINTS;
            self.tau = [0.0; N_JOINTS];
            self.lost_in_a_row = 0;
        }
    }

    fn record(&mut self, received: bool) {
        self.received[(self.seq as usize) % SUCCESS_WINDOW] = received;
    }

    fn enforce_position_limits(&mut self) {
        for i in 0..N_JOINTS {
            if self.q[i] < self.q_min[i] || self.q[i] > self.q_max[i] {
                self.q[i] = self.q[i].clamp(self.q_min[i], self.q_max[i]);
                self.dq[i] = 0.0;
                self.flags |= error_flags::JOINT_POSITION_LIMIT;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arm() -> FakeArm {
        FakeArm::new(&Config::defaults().unwrap()).unwrap()
    }

    fn answer(state: &ArmState, tau: [f64; N_JOINTS]) -> TorqueCommand {
        TorqueCommand {
            state_seq: state.seq,
            published_ns: 0,
            tau,
        }
    }

    #[test]
    fn idle_until_first_command_then_applies_it() {
        let mut a = arm();
        let s0 = a.state();
        let s1 = a.step(None);
        assert_eq!((s1.seq, a.mode(), s1.q), (1, ArmMode::Idle, s0.q));
        let s2 = a.step(Some(&answer(&s1, [1.0; N_JOINTS])));
        assert_eq!(a.mode(), ArmMode::Controlled);
        assert_eq!(s2.tau_commanded, [1.0; N_JOINTS]);
        assert!(s2.dq[0] > 0.0);
    }

    #[test]
    fn stale_commands_count_as_lost_and_too_many_stop_the_arm() {
        let mut a = arm();
        let s = a.step(None);
        let first = answer(&s, [0.0; N_JOINTS]);
        a.step(Some(&first));
        for _ in 0..20 {
            a.step(Some(&first)); // answers an old state: lost
            assert_eq!(a.mode(), ArmMode::Controlled);
        }
        let s = a.step(None);
        assert_eq!(a.mode(), ArmMode::Idle);
        assert_ne!(s.error_flags & error_flags::COMMUNICATION_CONSTRAINTS, 0);
        assert!(
            (s.control_command_success_rate - 0.79).abs() < 1e-12,
            "{}",
            s.control_command_success_rate
        );
    }

    #[test]
    fn joint_limits_stop_the_joint_and_raise_the_flag() {
        let mut a = arm();
        let mut s = a.step(None);
        for _ in 0..3000 {
            s = a.step(Some(&answer(&s, [0.0, 0.0, 0.0, 87.0, 0.0, 0.0, 0.0])));
        }
        assert!((s.q[3] - Config::defaults().unwrap().robot.q_max_rad[3]).abs() < 1e-12);
        assert_ne!(s.error_flags & error_flags::JOINT_POSITION_LIMIT, 0);
    }
}
