//! What the controller's io side knows of threads it cannot see into: the control thread beats
//! (a stamp each poll) and names the blocking call to the robot it is in, with that call's
//! deadline; the hand's threads name theirs. Lock-free words, written on the real-time path with
//! two atomic stores. The io side checks them every poll ([`Liveness::check`]): a control thread
//! that neither beats nor waits in a named call is stalled, a call past its deadline is a robot
//! that does not answer. franka-rs's TCP commands wait for their reply with no deadline of their
//! own (`network/tcp.rs` loops on a 10 ms poll for ever), so the io side enforces the deadline by
//! shutting the connection down ([`super::robot_line`]): the blocked call then fails at once.

pub use crate::robot_call::RobotCall;
use crate::state_machine::FaultRecord;
use core::sync::atomic::{AtomicU8, AtomicU64, Ordering};
use shm_types::FaultCode;

/// One thread's blocking call in progress, if any: the call and when it must have answered.
#[derive(Debug, Default)]
pub struct CallSlot {
    call: AtomicU8,
    deadline_ns: AtomicU64,
    /// The last call that returned past its deadline (cut for it), until taken.
    overran: AtomicU8,
    /// When the last call returned, ns: the thread was alive then (its next beat may be a
    /// moment away).
    left_ns: AtomicU64,
}

/// A call past its deadline.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Overdue {
    /// The call.
    pub call: RobotCall,
    /// How long it has waited, ns.
    pub waited_ns: u64,
}

impl CallSlot {
    /// `call` starts at `now_ns`. Two atomic stores: allowed on the real-time path.
    pub fn enter(&self, call: RobotCall, now_ns: u64) {
        // What overran before is no longer what the next failure is about.
        self.overran.store(0, Ordering::Relaxed);
        self.deadline_ns
            .store(now_ns.saturating_add(call.deadline_ns()), Ordering::Relaxed);
        self.call.store(call as u8, Ordering::Release);
    }

    /// The call returned (at `now_ns`): one past its deadline is kept for
    /// [`CallSlot::take_overran`].
    pub fn leave_at(&self, now_ns: u64) {
        if let Some(o) = self.overdue(now_ns) {
            self.overran.store(o.call as u8, Ordering::Relaxed);
        }
        self.left_ns.store(now_ns, Ordering::Relaxed);
        self.call.store(0, Ordering::Release);
    }

    /// The call returned, in time or not (not kept).
    pub fn leave(&self) {
        self.call.store(0, Ordering::Release);
    }

    /// Runs `f`, a blocking call to the robot or the hand, as `call`.
    pub fn during<T>(&self, call: RobotCall, f: impl FnOnce() -> T) -> T {
        self.enter(call, shm_types::monotonic_now_ns());
        let result = f();
        self.leave_at(shm_types::monotonic_now_ns());
        result
    }

    /// The last call that returned past its deadline since the last take: its failure is the
    /// robot not answering it (its connection was cut).
    pub fn take_overran(&self) -> Option<RobotCall> {
        RobotCall::from_code(self.overran.swap(0, Ordering::Relaxed))
    }

    /// The call in progress and its deadline, ns.
    fn current(&self) -> Option<(RobotCall, u64)> {
        let call = RobotCall::from_code(self.call.load(Ordering::Acquire))?;
        Some((call, self.deadline_ns.load(Ordering::Relaxed)))
    }

    /// The call in progress, if any.
    pub fn call(&self) -> Option<RobotCall> {
        self.current().map(|(c, _)| c)
    }

    /// The call in progress and how long it has waited at `now_ns`, ns.
    pub fn waiting(&self, now_ns: u64) -> Option<(RobotCall, u64)> {
        let (call, deadline) = self.current()?;
        let since = deadline.saturating_sub(call.deadline_ns());
        Some((call, now_ns.saturating_sub(since)))
    }

    /// The call in progress, if it is past its deadline at `now_ns`.
    pub fn overdue(&self, now_ns: u64) -> Option<Overdue> {
        let (call, deadline) = self.current()?;
        (now_ns > deadline).then(|| Overdue {
            call,
            waited_ns: now_ns - deadline + call.deadline_ns(),
        })
    }
}

/// The control thread's beat and its call.
#[derive(Debug, Default)]
pub struct Liveness {
    beat_ns: AtomicU64,
    /// The control thread's blocking call to the arm.
    pub arm: CallSlot,
}

/// What [`Liveness::check`] found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Beating, or in a call within its deadline (or not started yet).
    Alive,
    /// No beat for `silent_ns` and no call to wait for.
    Stalled {
        /// Time since the last beat, ns.
        silent_ns: u64,
    },
    /// The call is past its deadline.
    NotAnswering(Overdue),
}

impl Liveness {
    /// The control thread is alive at `now_ns` (every poll). One atomic store.
    pub fn beat(&self, now_ns: u64) {
        self.beat_ns.store(now_ns, Ordering::Relaxed);
    }

    /// When the control thread was last seen alive, ns (0: not yet): its last beat, or the
    /// return of its last call to the robot if that came later.
    pub fn last_beat_ns(&self) -> u64 {
        let left = self.arm.left_ns.load(Ordering::Relaxed);
        self.beat_ns.load(Ordering::Relaxed).max(left)
    }

    /// The control thread at `now_ns`, given `stall_ns`, the longest silence outside a call.
    pub fn check(&self, now_ns: u64, stall_ns: u64) -> Verdict {
        if let Some(overdue) = self.arm.overdue(now_ns) {
            return Verdict::NotAnswering(overdue);
        }
        let beat = self.last_beat_ns();
        let silent_ns = now_ns.saturating_sub(beat);
        if beat == 0 || self.arm.call().is_some() || silent_ns <= stall_ns {
            Verdict::Alive
        } else {
            Verdict::Stalled { silent_ns }
        }
    }
}

/// Which connection an alarm cuts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Line {
    /// The robot's (the control thread's).
    Arm,
    /// The hand's.
    Hand,
}

/// What the io side must do about a thread that hangs: cut `line`, and latch `fault` when
/// `latch` (a hand that still does not answer after its fault was raised is cut again, its
/// fault not raised again until it is heard).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Alarm {
    /// The fault.
    pub fault: FaultRecord,
    /// Whether the fault is to be latched (false: it was, for this outage).
    pub latch: bool,
    /// The connection to drop.
    pub line: Line,
}

/// The io side's watch over [`Liveness`] and the hand's call slots: each hang is raised once
/// (a call overdue, a stall), again only after the thread was seen alive since.
#[derive(Debug)]
pub struct Watchdog {
    stall_ns: u64,
    /// The hang raised last, still going on: (line, call; None for a stall).
    raised: Option<(Line, Option<RobotCall>)>,
    /// The hand's fault was raised and the hand has not been heard since.
    hand_out: bool,
}

impl Watchdog {
    /// A watch that calls the control thread stalled after `stall_ms` of silence.
    pub fn new(stall_ms: u32) -> Self {
        Self {
            stall_ns: u64::from(stall_ms) * 1_000_000,
            raised: None,
            hand_out: false,
        }
    }

    /// What to do at `now_ns` about the control thread (`liveness`) and the hand's threads
    /// (`hand`, their call slots; `hand_heard`, whether the hand reports its state), if anything.
    pub fn check(
        &mut self,
        liveness: &Liveness,
        hand: &[&CallSlot],
        hand_heard: bool,
        now_ns: u64,
    ) -> Option<Alarm> {
        if hand_heard {
            self.hand_out = false;
        }
        let ms = |ns: u64| ns as f64 * 1e-6;
        let found = match liveness.check(now_ns, self.stall_ns) {
            Verdict::NotAnswering(o) => Some((Line::Arm, Some(o))),
            Verdict::Stalled { silent_ns } => {
                let mut f = FaultRecord::plain(FaultCode::ControlThreadStalled);
                (f.value, f.limit) = (ms(silent_ns), ms(self.stall_ns));
                return self.raise((Line::Arm, None), f);
            }
            Verdict::Alive => hand
                .iter()
                .find_map(|slot| slot.overdue(now_ns))
                .map(|o| (Line::Hand, Some(o))),
        };
        let Some((line, Some(o))) = found else {
            self.raised = None;
            return None;
        };
        let mut f = FaultRecord::plain(FaultCode::RobotNotAnswering);
        (f.value, f.limit) = (ms(o.waited_ns), ms(o.call.deadline_ns()));
        f.call = Some(o.call);
        self.raise((line, Some(o.call)), f)
    }

    fn raise(&mut self, hang: (Line, Option<RobotCall>), fault: FaultRecord) -> Option<Alarm> {
        if self.raised == Some(hang) {
            return None;
        }
        self.raised = Some(hang);
        let line = hang.0;
        let latch = line == Line::Arm || !self.hand_out;
        self.hand_out |= line == Line::Hand;
        Some(Alarm { fault, latch, line })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn a_thread_back_from_a_long_call_is_alive_until_its_next_beat_is_due() {
        let l = Liveness::default();
        l.beat(1_000 * MS);
        l.arm.enter(RobotCall::Connect, 1_000 * MS);
        l.arm.leave_at(2_500 * MS);
        // Between the call's return and the next poll, no stall is seen.
        assert_eq!(l.check(2_501 * MS, 100 * MS), Verdict::Alive);
        assert_eq!(
            l.check(2_601 * MS, 100 * MS),
            Verdict::Stalled {
                silent_ns: 101 * MS
            }
        );
    }

    #[test]
    fn a_silent_thread_is_stalled_unless_it_waits_in_a_call_within_its_deadline() {
        let l = Liveness::default();
        assert_eq!(l.check(5_000 * MS, 100 * MS), Verdict::Alive, "not started");
        l.beat(1_000 * MS);
        assert_eq!(l.check(1_100 * MS, 100 * MS), Verdict::Alive);
        assert_eq!(
            l.check(1_101 * MS, 100 * MS),
            Verdict::Stalled {
                silent_ns: 101 * MS
            }
        );
        // In set_load since 1 000 ms: alive until its 1 s deadline, then not answering.
        l.arm.enter(RobotCall::SetLoad, 1_000 * MS);
        assert_eq!(l.check(2_000 * MS, 100 * MS), Verdict::Alive);
        assert_eq!(
            l.check(2_001 * MS, 100 * MS),
            Verdict::NotAnswering(Overdue {
                call: RobotCall::SetLoad,
                waited_ns: 1_001 * MS
            })
        );
        l.arm.leave_at(2_002 * MS);
        assert_eq!(l.arm.take_overran(), Some(RobotCall::SetLoad));
        assert_eq!(l.arm.take_overran(), None, "taken once");
        l.arm.enter(RobotCall::SetLoad, 2_100 * MS);
        l.arm.leave_at(2_200 * MS);
        assert_eq!(l.arm.take_overran(), None, "in time");
        l.beat(2_500 * MS);
        assert_eq!(l.check(2_550 * MS, 100 * MS), Verdict::Alive);
    }

    #[test]
    fn the_watchdog_raises_each_hang_once_naming_the_call_and_the_line_to_cut() {
        let l = Liveness::default();
        let hand = CallSlot::default();
        let mut w = Watchdog::new(100);
        l.beat(1_000 * MS);
        assert_eq!(w.check(&l, &[&hand], false, 1_050 * MS), None);
        let stalled = w.check(&l, &[&hand], false, 1_200 * MS).unwrap();
        assert_eq!(
            (stalled.fault.code, stalled.line),
            (FaultCode::ControlThreadStalled, Line::Arm)
        );
        assert!((stalled.fault.value - 200.0).abs() < 1e-9);
        assert_eq!(w.check(&l, &[&hand], false, 1_300 * MS), None, "once");
        l.beat(1_300 * MS);
        assert_eq!(w.check(&l, &[&hand], false, 1_310 * MS), None);
        // The hand's grasp past its 5 s deadline: the hand's line is cut.
        hand.enter(RobotCall::Grasp, 1_310 * MS);
        l.beat(6_320 * MS);
        let grasp = w.check(&l, &[&hand], false, 6_320 * MS).unwrap();
        assert_eq!(
            (grasp.fault.code, grasp.fault.call, grasp.line),
            (
                FaultCode::RobotNotAnswering,
                Some(RobotCall::Grasp),
                Line::Hand
            )
        );
        assert_eq!(
            grasp.fault.to_string(),
            "robot_not_answering: grasp: no answer within 5000 ms; the connection was dropped"
        );
        assert_eq!(w.check(&l, &[&hand], false, 6_330 * MS), None, "once");
        // The arm's call overdue while the hand's is too: the arm's first.
        l.arm.enter(RobotCall::SetLoad, 6_330 * MS);
        let load = w.check(&l, &[&hand], false, 7_331 * MS).unwrap();
        assert_eq!(
            (load.fault.call, load.line),
            (Some(RobotCall::SetLoad), Line::Arm)
        );
        assert!(load.latch);
        l.arm.leave();
        // The hand, not heard since its fault, hangs again reconnecting: cut, not raised again.
        hand.leave();
        l.beat(7_400 * MS);
        assert_eq!(w.check(&l, &[&hand], false, 7_400 * MS), None);
        hand.enter(RobotCall::GripperConnect, 7_400 * MS);
        l.beat(10_401 * MS);
        let again = w.check(&l, &[&hand], false, 10_401 * MS).unwrap();
        assert_eq!((again.line, again.latch), (Line::Hand, false));
        // Heard again, a later hang is a fault again.
        hand.leave();
        assert_eq!(w.check(&l, &[&hand], true, 10_402 * MS), None);
        hand.enter(RobotCall::Grasp, 10_402 * MS);
        l.beat(15_403 * MS);
        let later = w.check(&l, &[&hand], true, 15_403 * MS).unwrap();
        assert_eq!((later.line, later.latch), (Line::Hand, true));
    }
}
