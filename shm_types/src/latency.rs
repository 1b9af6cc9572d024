//! The latency trail: stamps carried forward from the camera to the arm, so that one run can be
//! profiled end to end.
//!
//! Every stamp is `CLOCK_MONOTONIC` in nanoseconds on the robot PC (one clock for every process
//! on the host); 0 means "not reached". A stage copies the trail of the sample it answers and
//! stamps its own stage.

use iceoryx2::prelude::ZeroCopySend;

/// A point in the pipeline that a sample may have passed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(usize)]
pub enum Stage {
    /// The camera exposed the frame.
    Captured = 0,
    /// The frame was published to shared memory.
    FramePublished = 1,
    /// Perception published the grounding result.
    Perceived = 2,
    /// The planner decided an action.
    Decided = 3,
    /// The dialogue question reached the user (or the answer came back).
    Asked = 4,
    /// The controller accepted the motion request.
    MotionAccepted = 5,
    /// The first torque command of the motion was sent.
    MotionStarted = 6,
    /// The motion finished.
    MotionDone = 7,
}

impl Stage {
    /// Every stage, in pipeline order.
    pub const ALL: [Stage; STAGES] = [
        Stage::Captured,
        Stage::FramePublished,
        Stage::Perceived,
        Stage::Decided,
        Stage::Asked,
        Stage::MotionAccepted,
        Stage::MotionStarted,
        Stage::MotionDone,
    ];

    /// Lower-case name for logs and reports.
    pub const fn name(self) -> &'static str {
        match self {
            Stage::Captured => "captured",
            Stage::FramePublished => "frame_published",
            Stage::Perceived => "perceived",
            Stage::Decided => "decided",
            Stage::Asked => "asked",
            Stage::MotionAccepted => "motion_accepted",
            Stage::MotionStarted => "motion_started",
            Stage::MotionDone => "motion_done",
        }
    }
}

/// Number of stages in a trail.
pub const STAGES: usize = 8;

/// Monotonic stamps, one per [`Stage`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
pub struct LatencyTrail {
    /// `stamps_ns[stage]`: CLOCK_MONOTONIC ns when the sample passed `stage`; 0 if it did not.
    pub stamps_ns: [u64; STAGES],
}

impl LatencyTrail {
    /// Stamps `stage` with the current monotonic time.
    pub fn stamp(&mut self, stage: Stage) {
        self.stamps_ns[stage as usize] = monotonic_now_ns();
    }

    /// The stamp of `stage`, if reached.
    pub fn at(&self, stage: Stage) -> Option<u64> {
        Some(self.stamps_ns[stage as usize]).filter(|&t| t != 0)
    }

    /// Nanoseconds from `from` to `to`, if both were reached in that order.
    pub fn span_ns(&self, from: Stage, to: Stage) -> Option<u64> {
        self.at(to)?.checked_sub(self.at(from)?)
    }
}

/// CLOCK_MONOTONIC now, ns. Served by the vDSO on Linux: no system call.
pub fn monotonic_now_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spans_need_both_stamps_in_order() {
        let mut trail = LatencyTrail::default();
        assert_eq!(trail.span_ns(Stage::Captured, Stage::Perceived), None);
        trail.stamps_ns[Stage::Captured as usize] = 100;
        trail.stamps_ns[Stage::Perceived as usize] = 350;
        assert_eq!(trail.span_ns(Stage::Captured, Stage::Perceived), Some(250));
        assert_eq!(trail.span_ns(Stage::Perceived, Stage::Captured), None);
        trail.stamp(Stage::Decided);
        assert!(trail.at(Stage::Decided).unwrap() > 0);
        assert_eq!(
            Stage::ALL.iter().map(|s| *s as usize).collect::<Vec<_>>(),
            (0..STAGES).collect::<Vec<_>>()
        );
    }
}
