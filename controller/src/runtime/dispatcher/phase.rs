//! Where the dispatcher's motions stand: the one handed to the control thread ([`ArmMotion`])
//! and the request that comes after it ([`NextRequest`]). The fault and the operator's stop are
//! latches beside them, not phases: either can hold while the arm still brakes.

use shm_types::MotionRequest;

/// A plan handed to the control thread: its request, and the epoch it was planned in.
#[derive(Debug, Clone, Copy)]
pub(super) struct Handed {
    /// The request.
    pub request: MotionRequest,
    /// The cancellation epoch it was planned in.
    pub epoch: u64,
}

/// The arm's motion, as handed to the control thread and reported back by it.
#[derive(Debug, Clone, Copy, Default)]
pub(super) enum ArmMotion {
    /// Nothing handed on: the arm holds.
    #[default]
    Holding,
    /// A plan handed on, its start not yet reported.
    Starting(Handed),
    /// A motion runs.
    Running(u64),
    /// The arm brakes to rest after a stop or a preemption, until the control thread reports
    /// `Stopped`.
    Braking {
        /// The motion being cut short, until its end is reported.
        cut: Option<u64>,
        /// A plan handed on before the braking, or planned from its rest, whose start (or
        /// refusal) is not yet reported: the control thread starts it at the end of a
        /// preemption's braking.
        start: Option<Handed>,
        /// The request the braking makes way for (None: an operator's stop); the first one,
        /// when several came during one braking.
        preempting_for: Option<u64>,
    },
}

impl ArmMotion {
    /// The motion running or being cut short, until its end is reported.
    pub fn running(&self) -> Option<u64> {
        match *self {
            ArmMotion::Running(id) => Some(id),
            ArmMotion::Braking { cut, .. } => cut,
            ArmMotion::Holding | ArmMotion::Starting(_) => None,
        }
    }

    /// The plan handed on whose start is not yet reported.
    pub fn starting(&self) -> Option<Handed> {
        match *self {
            ArmMotion::Starting(h) => Some(h),
            ArmMotion::Braking { start, .. } => start,
            ArmMotion::Holding | ArmMotion::Running(_) => None,
        }
    }

    /// Whether the arm brakes to rest.
    pub fn braking(&self) -> bool {
        matches!(self, ArmMotion::Braking { .. })
    }

    /// Whether anything is handed on (a motion starting, running or braking).
    pub fn busy(&self) -> bool {
        !matches!(self, ArmMotion::Holding)
    }

    /// The same motion braked for `preempting_for` (None: an operator's stop).
    pub fn braked(self, preempting_for: Option<u64>) -> Self {
        ArmMotion::Braking {
            cut: self.running(),
            start: self.starting(),
            preempting_for,
        }
    }

    /// The control thread started `request_id`: under a braking, it is cut short in turn.
    pub fn started(self, request_id: u64) -> Self {
        match self {
            ArmMotion::Braking {
                preempting_for,
                start,
                ..
            } => ArmMotion::Braking {
                cut: Some(request_id),
                start: start.filter(|h| h.request.request_id != request_id),
                preempting_for,
            },
            _ => ArmMotion::Running(request_id),
        }
    }

    /// Motion `request_id` ended (finished, cut short or aborted by a fault), or its start was
    /// refused; also when its start was never heard (an event lost).
    pub fn ended(self, request_id: u64) -> Self {
        match self {
            ArmMotion::Running(id) if id == request_id => ArmMotion::Holding,
            ArmMotion::Starting(h) if h.request.request_id == request_id => ArmMotion::Holding,
            ArmMotion::Braking {
                cut,
                start,
                preempting_for,
            } => ArmMotion::Braking {
                cut: cut.filter(|id| *id != request_id),
                // A plan started at a braking's end and cut short before it was heard starting.
                start: start.filter(|h| h.request.request_id != request_id),
                preempting_for,
            },
            other => other,
        }
    }

    /// The arm came to rest: what was cut short has ended (its end lost, if not heard); a plan
    /// queued for the braking's end starts now.
    pub fn at_rest(self) -> Self {
        match self {
            ArmMotion::Braking { start: Some(h), .. } => ArmMotion::Starting(h),
            ArmMotion::Braking { .. } => ArmMotion::Holding,
            other => other,
        }
    }
}

/// The request that comes after the motion handed on.
#[derive(Debug, Clone, Copy, Default)]
pub(super) enum NextRequest {
    /// None.
    #[default]
    None,
    /// On the planning thread.
    Planning(MotionRequest),
    /// To plan once the arm is at rest.
    Waiting(MotionRequest),
}

impl NextRequest {
    /// The request, whichever it is, leaving none.
    pub fn take(&mut self) -> Option<MotionRequest> {
        match core::mem::take(self) {
            NextRequest::None => None,
            NextRequest::Planning(r) | NextRequest::Waiting(r) => Some(r),
        }
    }

    /// The request on the planning thread.
    pub fn planning(&self) -> Option<&MotionRequest> {
        match self {
            NextRequest::Planning(r) => Some(r),
            _ => None,
        }
    }

    /// Whether a request waits for the arm to be at rest.
    pub fn waiting(&self) -> bool {
        matches!(self, NextRequest::Waiting(_))
    }
}
