//! The robot's 41 error flags (`franka::Errors`, libfranka's wire order) and the controller's
//! [`error_flags`] bits: one table, read both ways, so the fake robot raises exactly the flag a
//! real Panda would and the controller names what the robot named.

use franka::errors::{ERROR_COUNT, ERROR_NAMES};
use shm_types::error_flags;

/// Each bit of [`error_flags`] and the index of the robot error it stands for.
/// [`error_flags::OTHER_ROBOT_ERROR`] stands for every index not listed.
pub const FLAG_OF_ERROR: [(u32, usize); 7] = [
    (error_flags::JOINT_POSITION_LIMIT, 0),
    (error_flags::JOINT_VELOCITY_LIMIT, 3),
    (error_flags::JOINT_REFLEX, 6),
    (error_flags::COLLISION, 7),
    (error_flags::COMMUNICATION_CONSTRAINTS, 25),
    (error_flags::TORQUE_RATE_LIMIT, 32),
    (error_flags::TORQUE_LIMIT, 34),
];

/// The [`error_flags`] bits of the robot errors that are set.
pub fn flags_of(errors: &[bool; ERROR_COUNT]) -> u32 {
    let mut flags = 0;
    for (index, _) in errors.iter().enumerate().filter(|(_, set)| **set) {
        flags |= FLAG_OF_ERROR
            .iter()
            .find(|(_, i)| *i == index)
            .map_or(error_flags::OTHER_ROBOT_ERROR, |(bit, _)| *bit);
    }
    flags
}

/// The robot errors a fake robot raises for `flags` (the bits that stand for no single robot
/// error, such as [`error_flags::OTHER_ROBOT_ERROR`], raise none).
pub fn errors_of(flags: u32) -> [bool; ERROR_COUNT] {
    let mut errors = [false; ERROR_COUNT];
    for (bit, index) in FLAG_OF_ERROR {
        errors[index] = flags & bit != 0;
    }
    errors
}

/// The robot's names of the errors that are set, comma-separated, as `Display`
/// (allocation-free).
#[derive(Debug, Clone, Copy)]
pub struct RobotErrorNames<'a>(pub &'a [bool; ERROR_COUNT]);

impl core::fmt::Display for RobotErrorNames<'_> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let mut first = true;
        for (_, name) in self.0.iter().zip(ERROR_NAMES).filter(|(set, _)| **set) {
            if !first {
                f.write_str(", ")?;
            }
            f.write_str(name)?;
            first = false;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_flag_but_other_round_trips_through_the_robot_errors() {
        for (bit, name) in error_flags::NAMES {
            // The bits that stand for no single robot error.
            if !FLAG_OF_ERROR.iter().any(|(b, _)| *b == bit) {
                assert_eq!(errors_of(bit), [false; ERROR_COUNT], "{name}");
                continue;
            }
            let errors = errors_of(bit);
            assert_eq!(flags_of(&errors), bit, "{name}");
            // The controller's name of the flag is the robot's (and maybe a gloss).
            let robot = RobotErrorNames(&errors).to_string();
            assert!(name.starts_with(&robot), "{name} is not {robot}");
        }
        let all = FLAG_OF_ERROR.iter().fold(0, |f, (b, _)| f | b);
        assert_eq!(flags_of(&errors_of(all)), all);
    }

    #[test]
    fn an_unlisted_robot_error_is_another_robot_error_by_name() {
        let mut errors = [false; ERROR_COUNT];
        let power = ERROR_NAMES
            .iter()
            .position(|n| *n == "power_limit_violation")
            .unwrap();
        errors[power] = true;
        errors[7] = true;
        assert_eq!(
            flags_of(&errors),
            error_flags::OTHER_ROBOT_ERROR | error_flags::COLLISION
        );
        assert_eq!(
            RobotErrorNames(&errors).to_string(),
            "cartesian_reflex, power_limit_violation"
        );
        assert_eq!(flags_of(&[false; ERROR_COUNT]), 0);
    }
}
