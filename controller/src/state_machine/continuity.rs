//! Continuity of the arm's state stream: the sequence number and the robot clock must go
//! forward, one cycle at a time. A few lost states are the network's (counted); a jump beyond
//! what the robot tolerates, or anything that goes backwards (the arm restarted), is a fault.

use shm_types::ArmState;

/// What a new state says about the stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Continuity {
    /// The first state after start or recovery: the new baseline.
    First,
    /// The next state; `lost` states were skipped (0 normally), `dt_ns` of robot time passed.
    Next {
        /// States skipped since the previous one.
        lost: u64,
        /// Robot time since the previous state, ns.
        dt_ns: u64,
    },
    /// The same state again (a repeated sample): nothing to answer.
    Repeated,
    /// The sequence number or the clock went backwards: the arm restarted.
    Restarted {
        /// The previous sequence number.
        previous_seq: u64,
        /// This one.
        seq: u64,
    },
    /// The sequence number jumped by more than tolerated.
    Gap {
        /// States missing.
        missing: u64,
    },
}

/// Tracks the last state's sequence number and robot time.
#[derive(Debug, Clone, Default)]
pub struct StateContinuity {
    last: Option<(u64, u64)>,
    lost: u64,
}

impl StateContinuity {
    /// A tracker without a baseline.
    pub fn new() -> Self {
        Self::default()
    }

    /// Classifies `state`; a gap above `max_gap` missing states is [`Continuity::Gap`]. The
    /// baseline moves to `state` unless it went backwards or repeated.
    pub fn observe(&mut self, state: &ArmState, max_gap: u64) -> Continuity {
        let now = (state.seq, state.robot_time_ns);
        let Some((seq, time)) = self.last else {
            self.last = Some(now);
            return Continuity::First;
        };
        if now == (seq, time) {
            return Continuity::Repeated;
        }
        if state.seq <= seq || state.robot_time_ns <= time {
            return Continuity::Restarted {
                previous_seq: seq,
                seq: state.seq,
            };
        }
        self.last = Some(now);
        let missing = state.seq - seq - 1;
        if missing > max_gap {
            return Continuity::Gap { missing };
        }
        self.lost += missing;
        Continuity::Next {
            lost: missing,
            dt_ns: state.robot_time_ns - time,
        }
    }

    /// Forgets the baseline (after a recovery the arm may have restarted from 0).
    pub fn reset(&mut self) {
        self.last = None;
    }

    /// States lost in tolerated gaps, since start.
    pub fn lost(&self) -> u64 {
        self.lost
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(seq: u64) -> ArmState {
        ArmState {
            seq,
            robot_time_ns: seq * 1_000_000,
            ..Default::default()
        }
    }

    #[test]
    fn classifies_next_gaps_repeats_and_restarts() {
        let mut c = StateContinuity::new();
        assert_eq!(c.observe(&state(5), 20), Continuity::First);
        assert_eq!(
            c.observe(&state(6), 20),
            Continuity::Next {
                lost: 0,
                dt_ns: 1_000_000
            }
        );
        assert_eq!(c.observe(&state(6), 20), Continuity::Repeated);
        assert_eq!(
            c.observe(&state(9), 20),
            Continuity::Next {
                lost: 2,
                dt_ns: 3_000_000
            }
        );
        assert_eq!(c.lost(), 2);
        assert_eq!(
            c.observe(&state(30), 20),
            Continuity::Next {
                lost: 20,
                dt_ns: 21_000_000
            }
        );
        assert_eq!(c.observe(&state(52), 20), Continuity::Gap { missing: 21 });
        assert_eq!(
            c.observe(&state(0), 20),
            Continuity::Restarted {
                previous_seq: 52,
                seq: 0
            }
        );
        c.reset();
        assert_eq!(c.observe(&state(0), 20), Continuity::First);
    }

    #[test]
    fn a_clock_that_goes_backwards_is_a_restart_even_if_seq_advances() {
        let mut c = StateContinuity::new();
        c.observe(&state(10), 20);
        let mut s = state(11);
        s.robot_time_ns = 5;
        assert!(matches!(c.observe(&s, 20), Continuity::Restarted { .. }));
    }
}
