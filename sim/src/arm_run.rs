//! The fake arm as a process: the robot's clock at 1 kHz over iceoryx2.
//!
//! Each cycle publishes the state, then waits for the command that answers it, polling every
//! [`POLL_NS`] so the arrival time is measured (state published -> command received: the
//! latency a real robot would see). With the real-time clock the arm steps at the next 1 ms
//! deadline whatever happened; in lockstep it steps as soon as the answer is in, and while it is
//! under torque control at the latest [`LOCKSTEP_PATIENCE_NS`] after it began to wait, counting
//! the command lost, so a controller that falls silent meets the same rules (its reflex comes
//! after 21 waits, not 21 ms). An arm that expects no command (idle, braked, no Move over FCI)
//! waits one period, so a lockstep arm between motions still runs at 1 kHz or faster.

use crate::fake_arm::{ArmMode, FakeArm};
use crate::rapier_scene::ObjectPose;
use core::time::Duration;
use igrasp_config::ArmClock;
use node::LatencyReport;
use node::ipc::{Publisher, Subscriber};
use node::pacer::{Pacer, set_timer_slack_ns, sleep_until_ns};
use node::process::{Process, ProcessError};
use robot_model::PANDA;
use shm_types::{
    ArmRecovery, ArmState, GripperCommand, ObjectPoses, PlacedObject, TorqueCommand,
    grounding::MAX_OBJECTS, monotonic_now_ns,
};

/// Time between polls for the answer, ns.
pub const POLL_NS: u64 = 10_000;
/// How long a lockstep arm waits for the answer to its state before counting it lost, ns.
/// Simulated time stands still while it waits, so a controller that a loaded machine
/// deschedules pauses the simulation instead of losing commands (docs/hil.md; the controller's
/// own watchdog gets a lockstep run's 500 ms, `igrasp::run_config`). A controller that stays
/// silent meets its reflex 21 waits later, 5.25 s.
pub const LOCKSTEP_PATIENCE_NS: u64 = 250_000_000;
/// Object poses are published every this many cycles (50 Hz).
pub(crate) const POSES_EVERY: u64 = 20;
/// Checking for SIGINT/SIGTERM costs a system call: every this many cycles.
pub(crate) const SIGNAL_EVERY: u64 = 10;

/// The services the arm serves.
struct ArmPorts {
    states: Publisher<ArmState>,
    poses: Publisher<ObjectPoses>,
    commands: Subscriber<TorqueCommand>,
    gripper: Subscriber<GripperCommand>,
    recovery: Subscriber<ArmRecovery>,
}

/// States remembered for timing the answers that come late, cycles.
const LATE_WINDOW: usize = 64;

/// What a run measured.
pub struct ArmRun {
    /// State published -> answering command received, late answers included.
    pub latency: LatencyReport,
    /// (seq, published ns) of the last [`LATE_WINDOW`] states, by seq modulo the window.
    sent: [(u64, u64); LATE_WINDOW],
    /// Cycles whose deadline had passed by more than a period (real-time clock).
    pub overruns: u64,
    /// The clock used.
    pub clock: ArmClock,
}

impl ArmRun {
    /// A run on `clock`, timing answers under `what`.
    pub(crate) fn new(what: &'static str, clock: ArmClock) -> Self {
        Self {
            latency: LatencyReport::new(what),
            sent: [(u64::MAX, 0); LATE_WINDOW],
            overruns: 0,
            clock,
        }
    }
}

/// Runs `arm` until SIGINT/SIGTERM.
pub fn run(
    p: &Process,
    mut arm: FakeArm,
    clock: ArmClock,
) -> Result<(FakeArm, ArmRun), ProcessError> {
    let mut ports = ArmPorts {
        states: p.ipc.publisher()?,
        poses: p.ipc.publisher()?,
        commands: p.ipc.subscriber()?,
        gripper: p.ipc.subscriber()?,
        recovery: p.ipc.subscriber()?,
    };
    set_timer_slack_ns(1_000);
    let mut run = ArmRun::new("state->command at the arm", clock);
    let mut pacer = Pacer::new(PANDA.interface.control_period_ns);
    let mut poses = Vec::with_capacity(MAX_OBJECTS);
    let mut state = arm.state();
    let mut flags = 0;
    p.ready();
    for cycle in 0u64.. {
        if cycle.is_multiple_of(POSES_EVERY) {
            publish_poses(&ports.poses, &arm, &mut poses, state.seq)?;
        }
        state.published_ns = monotonic_now_ns();
        ports.states.send(state)?;
        run.published(state.seq, state.published_ns);
        if state.error_flags != flags {
            flags = state.error_flags;
            log_reflex(&arm, flags);
        }
        let command = await_answer(
            || ports.commands.receive(),
            |c| c.state_seq,
            state.seq,
            arm.mode() == ArmMode::Controlled,
            &mut pacer,
            &mut run,
        )?;
        if ports.recovery.receive_latest()?.is_some() {
            tracing::info!("recovering from {:#x}", arm.flags());
            arm.recover();
        }
        while let Some(g) = ports.gripper.receive()? {
            arm.command_gripper(&g);
        }
        state = arm.step(command.as_ref());
        if cycle.is_multiple_of(SIGNAL_EVERY) && !p.ipc.wait(Duration::ZERO) {
            break;
        }
    }
    run.overruns = pacer.overruns();
    tracing::info!(cycles = state.seq, overruns = run.overruns, commands = %ports.commands.gate(), "stopped");
    Ok((arm, run))
}

/// Waits for the command answering state `seq` until the cycle's deadline (real-time clock)
/// or until it arrives (lockstep: never beyond [`LOCKSTEP_PATIENCE_NS`] from the call when the
/// arm is `commanded`, one period when it is not); returns the newest command seen.
/// `receive` yields the commands that have arrived, `seq_of` the state each answers.
pub(crate) fn await_answer<C, E>(
    mut receive: impl FnMut() -> Result<Option<C>, E>,
    seq_of: impl Fn(&C) -> u64,
    seq: u64,
    commanded: bool,
    pacer: &mut Pacer,
    run: &mut ArmRun,
) -> Result<Option<C>, E> {
    let mut newest: Option<C> = None;
    let mut answered = false;
    let deadline = match (run.clock, commanded) {
        (ArmClock::Realtime, _) => pacer.next_ns(),
        // From the call, not from the pacer: the time the arm itself spent stepping or
        // descheduled is not taken from the controller's.
        (ArmClock::Lockstep, true) => monotonic_now_ns() + LOCKSTEP_PATIENCE_NS,
        (ArmClock::Lockstep, false) => monotonic_now_ns() + PANDA.interface.control_period_ns,
    };
    loop {
        while let Some(c) = receive()? {
            answered |= seq_of(&c) == seq;
            // Late answers count too: the tail is what a real-time PC is judged by.
            run.record_answer(seq_of(&c), monotonic_now_ns());
            newest = Some(c);
        }
        let now = monotonic_now_ns();
        if run.clock == ArmClock::Lockstep && (answered || now >= deadline) {
            pacer.restart();
            return Ok(newest);
        }
        if now >= deadline {
            pacer.wait();
            return Ok(newest);
        }
        // Polling, not sleeping on the socket: a core that idles between commands wakes late
        // and overruns the deadline (docs/performance.md).
        sleep_until_ns((now + POLL_NS).min(deadline));
    }
}

/// Logs the arm's latched reflexes `flags` (and the contacts of a collision).
pub(crate) fn log_reflex(arm: &FakeArm, flags: u32) {
    let names = shm_types::error_flags::Names(flags);
    match arm.reflex_detail() {
        Some(detail) => tracing::warn!(flags = %names, detail, "reflex"),
        None => tracing::warn!(flags = %names, "reflex"),
    }
}

pub(crate) fn publish_poses(
    out: &Publisher<ObjectPoses>,
    arm: &FakeArm,
    poses: &mut Vec<ObjectPose>,
    seq: u64,
) -> Result<(), ProcessError> {
    arm.object_poses(poses);
    if poses.is_empty() {
        return Ok(());
    }
    let mut sample = ObjectPoses {
        arm_seq: seq,
        ..Default::default()
    };
    for (slot, p) in sample.objects.iter_mut().zip(poses.iter()) {
        *slot = PlacedObject {
            id: p.id,
            reserved: 0,
            position_in_base_m: p.position_m,
            orientation_xyzw: p.orientation_xyzw,
        };
        sample.n_objects += 1;
    }
    out.send(sample)?;
    Ok(())
}

impl ArmRun {
    pub(crate) fn published(&mut self, seq: u64, at_ns: u64) {
        self.sent[seq as usize % LATE_WINDOW] = (seq, at_ns);
    }

    /// Times the answer to state `seq`, if that state is still remembered.
    fn record_answer(&mut self, seq: u64, now_ns: u64) {
        let (s, at) = self.sent[seq as usize % LATE_WINDOW];
        if s == seq {
            self.latency.record_since(at, now_ns);
            // Each state is answered once: a repeat is not timed twice.
            self.sent[seq as usize % LATE_WINDOW].0 = u64::MAX;
        }
    }

    /// The run's report with the arm's counters, as one JSON object.
    pub fn report(&self, arm: &FakeArm) -> serde_json::Value {
        let c = arm.counters();
        let answered = c.received + c.lost;
        serde_json::json!({
            "engine": arm.engine().name(),
            "clock": match self.clock { ArmClock::Realtime => "realtime", ArmClock::Lockstep => "lockstep" },
            "cycles": c.cycles,
            "received": c.received,
            "lost_commands": c.lost,
            "success_rate": if answered == 0 { 1.0 } else { c.received as f64 / answered as f64 },
            "min_window_success_rate": c.min_success_rate_permille as f64 / 1000.0,
            "reflexes": c.reflexes,
            "flags": arm.flags(),
            "first_reflex": c.first_reflex.map(|r| serde_json::json!({
                "seq": r.seq,
                "flag": shm_types::error_flags::Names(r.flag).to_string(),
                "window_success_rate": r.success_rate_permille as f64 / 1000.0,
            })),
            "reflex_detail": arm.reflex_detail(),
            "overruns": self.overruns,
            "object_masses_kg": arm.engine().object_masses_kg(),
            "latency": self.latency.summary_json(),
            "latency_histogram_10us": self.latency.buckets(10_000)
                .into_iter()
                .filter(|b| b.1 > 0)
                .map(|(start, n)| [start / 1000, n])
                .collect::<Vec<_>>(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What [`await_answer`] did: its result, how long it took (ns) and how often it polled.
    struct Waited {
        got: Option<u64>,
        ns: u64,
        polls: u64,
    }

    /// `await_answer` on `clock` for state 7, called `late_ns` after the pacer's last restart
    /// (the arm's own step), with the commands that `answers` yields poll by poll.
    fn wait_on(clock: ArmClock, commanded: bool, late_ns: u64, answers: &[Option<u64>]) -> Waited {
        let mut run = ArmRun::new("test", clock);
        let mut pacer = Pacer::new(PANDA.interface.control_period_ns);
        pacer.restart();
        sleep_until_ns(monotonic_now_ns() + late_ns);
        let start = monotonic_now_ns();
        run.published(7, start);
        let mut polls = 0;
        let receive = || {
            polls += 1;
            Ok::<_, ()>(answers.get(polls as usize - 1).copied().flatten())
        };
        let got = await_answer(receive, |c| *c, 7, commanded, &mut pacer, &mut run).unwrap();
        let ns = monotonic_now_ns() - start;
        Waited { got, ns, polls }
    }

    #[test]
    fn lockstep_steps_on_the_answer_and_keeps_the_newest_command() {
        // An answer to an older state first, then the one to state 7 on the third poll.
        let w = wait_on(ArmClock::Lockstep, true, 0, &[Some(6), None, Some(7)]);
        assert_eq!(w.got, Some(7));
        let w = wait_on(ArmClock::Lockstep, true, 0, &[Some(7)]);
        assert_eq!(w.got, Some(7));
    }

    #[test]
    fn a_silent_controller_is_waited_for_longer_in_lockstep_than_in_real_time() {
        // The monotonic clock has passed the deadline when it returns: lower bounds hold anywhere.
        let w = wait_on(ArmClock::Lockstep, true, 0, &[]);
        assert_eq!(w.got, None);
        assert!(w.ns >= LOCKSTEP_PATIENCE_NS, "{} ns", w.ns);
        // An answer to an older state is kept, but is no answer: the arm waits on.
        let w = wait_on(ArmClock::Lockstep, true, 0, &[Some(6)]);
        assert_eq!(w.got, Some(6));
        assert!(w.ns >= LOCKSTEP_PATIENCE_NS, "{} ns", w.ns);
        let w = wait_on(ArmClock::Realtime, true, 0, &[]);
        assert_eq!(w.got, None);
    }

    #[test]
    fn the_time_the_arm_spent_stepping_is_not_taken_from_the_controller() {
        // The arm was 60 ms late itself (a slow contact step, a descheduled process): the
        // controller still has its whole patience, and its answer on the second poll counts.
        let w = wait_on(ArmClock::Lockstep, true, 60_000_000, &[None, Some(7)]);
        assert_eq!(w.got, Some(7));
    }

    #[test]
    fn an_arm_that_expects_no_command_waits_one_period_in_lockstep() {
        // Polls are at least POLL_NS apart: an upper bound on their count that no scheduler
        // can break.
        let w = wait_on(ArmClock::Lockstep, false, 0, &[]);
        assert_eq!(w.got, None);
        assert!(
            w.polls <= PANDA.interface.control_period_ns / POLL_NS + 2,
            "{} polls",
            w.polls
        );
        let w = wait_on(ArmClock::Lockstep, false, 0, &[None, Some(7)]);
        assert_eq!(w.got, Some(7));
    }
}
