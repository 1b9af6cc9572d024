//! The robot's error report as franka-rs reads it, named for the fault messages; which error
//! has a wire flag of its own is [`robot_model::errors`]' table, checked here against the
//! client's list.

use franka::errors::{ERROR_COUNT, ERROR_NAMES};

const _: () = assert!(ERROR_COUNT == robot_model::errors::ERROR_COUNT);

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
    use robot_model::errors::{FLAG_OF_ERROR, errors_of, flags_of};
    use shm_types::error_flags;

    #[test]
    fn the_table_names_each_error_where_the_client_reports_it() {
        for e in FLAG_OF_ERROR {
            assert_eq!(ERROR_NAMES[e.index], e.name);
            assert_eq!(RobotErrorNames(&errors_of(e.flag)).to_string(), e.name);
        }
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
    }
}
