//! What a `Recover` asked for does with the robot, by the mode the robot reports while this
//! controller does not control it.
//!
//! Outside this controller's control session a robot in `Move` is ending a motion this
//! controller ran over a connection it lost (its communication reflex ends it 20 ms after the
//! last command), or is moved by another controller (Desk, another client). The first passes
//! by itself, as does a recovery already under way, so the request waits, but only
//! [`WAIT_MOVING_STATES`] (or [`WAIT_RECOVERING_STATES`]) robot states: a robot busy longer is someone else's, and a reflex that
//! ends their motion must not be recovered on a request made before it. A robot that needs a
//! person (its user stop pressed, guided by hand) must not be resumed by a request made before
//! that person was done either. Such a request is spent, and says why.

use franka::RobotMode;

/// Robot states a recovery waits for a robot in `Move`: five times the 20 ms in which a Panda
/// ends a motion whose commands stopped.
pub const WAIT_MOVING_STATES: u32 = 100;
/// Robot states a recovery waits for a robot already recovering (asked from Desk, say): most
/// of the 5 s any recovery may take (`runtime::RECOVERY_TIMEOUT_NS`).
pub const WAIT_RECOVERING_STATES: u32 = 3000;

/// The step a recovery takes with the robot in a mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RecoveryStep {
    /// The robot is ready: only this controller's latched fault is cleared.
    Ready,
    /// The robot is in a reflex: its automatic error recovery clears it.
    AutomaticRecovery,
    /// The robot is in a mode that passes by itself: asked again at the next state.
    Wait,
    /// The robot cannot be recovered from here: the request fails with this reason.
    Impossible(&'static str),
}

impl RecoveryStep {
    /// The step for a robot reporting `mode` after the request has waited `waited` states.
    pub fn for_mode(mode: RobotMode, waited: u32) -> Self {
        match mode {
            RobotMode::Idle => Self::Ready,
            RobotMode::Reflex => Self::AutomaticRecovery,
            RobotMode::Move if waited < WAIT_MOVING_STATES => Self::Wait,
            RobotMode::AutomaticErrorRecovery if waited < WAIT_RECOVERING_STATES => Self::Wait,
            RobotMode::Move | RobotMode::AutomaticErrorRecovery => Self::Impossible(
                "the robot stays busy under another controller (Desk or another client)",
            ),
            RobotMode::UserStopped => {
                Self::Impossible("the robot's user stop is pressed: release it")
            }
            RobotMode::Guiding => Self::Impossible("the robot is being guided: end guiding"),
            RobotMode::Other => Self::Impossible(
                "the robot is in a mode this controller cannot recover it from (see Desk)",
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_person_s_modes_spend_a_recovery_and_passing_ones_are_waited_for_a_bounded_time() {
        use RecoveryStep::*;
        let step = |mode| RecoveryStep::for_mode(mode, 0);
        assert_eq!(step(RobotMode::Idle), Ready);
        assert_eq!(step(RobotMode::Reflex), AutomaticRecovery);
        for (passing, states) in [
            (RobotMode::Move, WAIT_MOVING_STATES),
            (RobotMode::AutomaticErrorRecovery, WAIT_RECOVERING_STATES),
        ] {
            assert_eq!(RecoveryStep::for_mode(passing, states - 1), Wait);
            assert_eq!(
                RecoveryStep::for_mode(passing, states),
                Impossible(
                    "the robot stays busy under another controller (Desk or another client)"
                )
            );
        }
        // Waiting changes nothing for a robot that is ready or needs a person.
        assert_eq!(
            RecoveryStep::for_mode(RobotMode::Reflex, WAIT_RECOVERING_STATES),
            AutomaticRecovery
        );
        for (mode, words) in [
            (RobotMode::UserStopped, "user stop"),
            (RobotMode::Guiding, "guided"),
            (RobotMode::Other, "Desk"),
        ] {
            let Impossible(why) = step(mode) else {
                panic!("{mode:?} is recovered")
            };
            assert!(why.contains(words), "{mode:?}: {why}");
        }
    }
}
