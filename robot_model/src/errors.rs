//! The Franka robot's errors that the system tells apart, by their place in the robot's error
//! report (41 flags in libfranka's wire order), and the wire's [`error_flags`] bits that stand
//! for them: one table, read both ways, so a fake robot raises exactly the flag a real one
//! would and the controller names what the robot named.

use shm_types::error_flags;

/// Flags in the robot's error report (`franka::Errors`).
pub const ERROR_COUNT: usize = 41;

/// One robot error the system tells apart.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RobotError {
    /// The [`error_flags`] bit that stands for it.
    pub flag: u32,
    /// Its index in the robot's error report.
    pub index: usize,
    /// The robot's name of it.
    pub name: &'static str,
}

/// The robot errors with a bit of their own. [`error_flags::OTHER_ROBOT_ERROR`] stands for
/// every other index.
pub const FLAG_OF_ERROR: [RobotError; 7] = [
    RobotError {
        flag: error_flags::JOINT_POSITION_LIMIT,
        index: 0,
        name: "joint_position_limits_violation",
    },
    RobotError {
        flag: error_flags::JOINT_VELOCITY_LIMIT,
        index: 3,
        name: "joint_velocity_violation",
    },
    RobotError {
        flag: error_flags::JOINT_REFLEX,
        index: 6,
        name: "joint_reflex",
    },
    RobotError {
        flag: error_flags::COLLISION,
        index: 7,
        name: "cartesian_reflex",
    },
    RobotError {
        flag: error_flags::COMMUNICATION_CONSTRAINTS,
        index: 25,
        name: "communication_constraints_violation",
    },
    RobotError {
        flag: error_flags::TORQUE_RATE_LIMIT,
        index: 32,
        name: "controller_torque_discontinuity",
    },
    RobotError {
        flag: error_flags::TORQUE_LIMIT,
        index: 34,
        name: "tau_J_range_violation",
    },
];

/// The [`error_flags`] bits of the robot errors that are set.
pub fn flags_of(errors: &[bool; ERROR_COUNT]) -> u32 {
    let mut flags = 0;
    for (index, _) in errors.iter().enumerate().filter(|(_, set)| **set) {
        flags |= FLAG_OF_ERROR
            .iter()
            .find(|e| e.index == index)
            .map_or(error_flags::OTHER_ROBOT_ERROR, |e| e.flag);
    }
    flags
}

/// The robot errors a fake robot raises for `flags` (the bits that stand for no single robot
/// error, such as [`error_flags::OTHER_ROBOT_ERROR`], raise none).
pub fn errors_of(flags: u32) -> [bool; ERROR_COUNT] {
    let mut errors = [false; ERROR_COUNT];
    for e in FLAG_OF_ERROR {
        errors[e.index] = flags & e.flag != 0;
    }
    errors
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_listed_flag_round_trips_and_the_others_raise_nothing() {
        for (bit, name) in error_flags::NAMES {
            match FLAG_OF_ERROR.iter().find(|e| e.flag == bit) {
                Some(e) => {
                    assert_eq!(flags_of(&errors_of(bit)), bit, "{name}");
                    // The wire's name of the flag is the robot's (and maybe a gloss).
                    assert!(name.starts_with(e.name), "{name} is not {}", e.name);
                }
                None => assert_eq!(errors_of(bit), [false; ERROR_COUNT], "{name}"),
            }
        }
        let all = FLAG_OF_ERROR.iter().fold(0, |f, e| f | e.flag);
        assert_eq!(flags_of(&errors_of(all)), all);
    }

    #[test]
    fn an_unlisted_robot_error_is_another_robot_error() {
        let mut errors = [false; ERROR_COUNT];
        errors[26] = true; // power_limit_violation
        errors[7] = true;
        assert_eq!(
            flags_of(&errors),
            error_flags::OTHER_ROBOT_ERROR | error_flags::COLLISION
        );
        assert_eq!(flags_of(&[false; ERROR_COUNT]), 0);
    }
}
