//! A Panda's [`franka::RobotState`] as the controller's [`ArmState`]: the same contract the fake
//! arm keeps over shared memory, so one state machine serves both.

use franka::RobotMode;
use robot_model::errors::flags_of;
use robot_model::{ArmDynamics, PANDA};
use shm_types::{ArmState, error_flags};

/// What the Franka Hand last reported, folded into every arm state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandReading {
    /// Finger distance, m.
    pub width_m: f64,
    /// Whether the hand holds an object by the grasp rule.
    pub grasped: bool,
    /// Whether the hand is heard at all (false: `grasped` says nothing).
    pub heard: bool,
}

impl Default for HandReading {
    /// A hand not heard yet.
    fn default() -> Self {
        Self {
            width_m: 0.0,
            grasped: false,
            heard: false,
        }
    }
}

/// The [`error_flags`] of a robot's mode with `errors` its current errors' flags: a robot that
/// is neither idle, moving, in a reflex nor recovering from one is not available to external
/// control; a reflex whose errors are empty is still a reflex.
pub fn mode_flags(mode: RobotMode, errors: u32) -> u32 {
    match mode {
        RobotMode::Idle | RobotMode::Move | RobotMode::AutomaticErrorRecovery => 0,
        RobotMode::Reflex if errors == 0 => error_flags::OTHER_ROBOT_ERROR,
        RobotMode::Reflex => 0,
        RobotMode::UserStopped | RobotMode::Guiding | RobotMode::Other => error_flags::USER_STOPPED,
    }
}

/// The robot's state at host time `received_ns` as an [`ArmState`].
///
/// The robot's `time` (its message id, 1 per ms) is the sequence; the measured torques `tau_J`
/// include gravity on a Panda, so the model's gravity `g(q)` is subtracted to keep the
/// controller's contract (gravity excluded); the errors and the mode become [`error_flags`].
/// Allocation-free.
pub fn arm_state_of(
    robot: &franka::RobotState,
    hand: HandReading,
    model: &ArmDynamics,
    received_ns: u64,
) -> ArmState {
    let seq = robot.time.as_millis();
    let gravity = model.gravity(&robot.q);
    let errors = flags_of(&robot.current_errors.0);
    ArmState {
        seq,
        robot_time_ns: seq.saturating_mul(PANDA.interface.control_period_ns),
        published_ns: received_ns,
        q: robot.q,
        dq: robot.dq,
        tau_measured: core::array::from_fn(|i| robot.tau_J[i] - gravity[i]),
        tau_commanded: robot.tau_J_d,
        gripper_width_m: hand.width_m,
        control_command_success_rate: robot.control_command_success_rate,
        error_flags: errors | mode_flags(robot.robot_mode, errors),
        grasped: if hand.heard {
            u8::from(hand.grasped)
        } else {
            shm_types::GRASP_UNHEARD
        },
        reserved: [0; 3],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use robot_model::PANDA;

    #[test]
    fn the_robots_state_keeps_the_controllers_contract() {
        let model = ArmDynamics::new(PANDA.chain().unwrap());
        let q = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];
        let g = model.gravity(&q);
        let mut robot = franka::RobotState {
            q,
            dq: [0.02; 7],
            tau_J_d: [0.5; 7],
            control_command_success_rate: 0.98,
            time: franka::Duration::from_millis(1234),
            robot_mode: RobotMode::Move,
            ..Default::default()
        };
        robot.tau_J = core::array::from_fn(|i| g[i] + 1.0);
        robot.current_errors.0[25] = true;
        let hand = HandReading {
            width_m: 0.04,
            grasped: true,
            heard: true,
        };
        let unheard = arm_state_of(&robot, HandReading::default(), &model, 99);
        assert_eq!(unheard.grasped, shm_types::GRASP_UNHEARD);
        let s = arm_state_of(&robot, hand, &model, 99);
        assert_eq!(
            (s.seq, s.robot_time_ns, s.published_ns),
            (1234, 1_234_000_000, 99)
        );
        // Gravity out of the measured torques, as the fake arm's contract has them.
        for i in 0..7 {
            assert!((s.tau_measured[i] - 1.0).abs() < 1e-12);
        }
        assert_eq!((s.q, s.dq, s.tau_commanded), (q, [0.02; 7], [0.5; 7]));
        assert_eq!((s.gripper_width_m, s.grasped), (0.04, 1));
        assert_eq!(s.error_flags, error_flags::COMMUNICATION_CONSTRAINTS);
        // A robot whose user stop is pressed is not under control, whatever its errors say.
        robot.current_errors.0[25] = false;
        robot.robot_mode = RobotMode::UserStopped;
        let s = arm_state_of(&robot, hand, &model, 99);
        assert_eq!(s.error_flags, error_flags::USER_STOPPED);
        for ok in [
            RobotMode::Idle,
            RobotMode::Move,
            RobotMode::AutomaticErrorRecovery,
        ] {
            assert_eq!(mode_flags(ok, 0), 0);
        }
        // A reflex with no error named is a reflex all the same.
        assert_eq!(
            mode_flags(RobotMode::Reflex, 0),
            error_flags::OTHER_ROBOT_ERROR
        );
        assert_eq!(mode_flags(RobotMode::Reflex, error_flags::COLLISION), 0);
    }
}
