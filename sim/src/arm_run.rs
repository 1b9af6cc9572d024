//! The fake arm as a process: the robot's clock at 1 kHz over iceoryx2.
//!
//! Each cycle publishes the state, then waits for the command that answers it, polling every
//! [`POLL_NS`] so the arrival time is measured (state published -> command received: the
//! latency a real robot would see). With the real-time clock the arm steps at the next 1 ms
//! deadline whatever happened; in lockstep it steps as soon as the answer is in, and at the
//! latest 1 ms after the state, so a controller that falls silent meets the same rules.

use crate::fake_arm::FakeArm;
use crate::rapier_scene::ObjectPose;
use core::time::Duration;
use igrasp_config::ArmClock;
use igrasp_config::hardware::CONTROL_PERIOD_NS;
use shm_types::ipc::{Publisher, Subscriber};
use shm_types::pacer::{Pacer, set_timer_slack_ns, sleep_until_ns};
use shm_types::process::{Process, ProcessError};
use shm_types::{
    ArmRecovery, ArmState, GripperCommand, LatencyReport, ObjectPoses, PlacedObject, TorqueCommand,
    grounding::MAX_OBJECTS, monotonic_now_ns,
};

/// Time between polls for the answer, ns.
pub const POLL_NS: u64 = 10_000;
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
    let mut pacer = Pacer::new(CONTROL_PERIOD_NS);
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
/// or until it arrives (lockstep, never beyond the deadline); returns the newest command seen.
/// `receive` yields the commands that have arrived, `seq_of` the state each answers.
pub(crate) fn await_answer<C, E>(
    mut receive: impl FnMut() -> Result<Option<C>, E>,
    seq_of: impl Fn(&C) -> u64,
    seq: u64,
    pacer: &mut Pacer,
    run: &mut ArmRun,
) -> Result<Option<C>, E> {
    let mut newest: Option<C> = None;
    let mut answered = false;
    loop {
        while let Some(c) = receive()? {
            answered |= seq_of(&c) == seq;
            // Late answers count too: the tail is what a real-time PC is judged by.
            run.record_answer(seq_of(&c), monotonic_now_ns());
            newest = Some(c);
        }
        let now = monotonic_now_ns();
        if answered && run.clock == ArmClock::Lockstep {
            pacer.restart();
            return Ok(newest);
        }
        if now >= pacer.next_ns() {
            pacer.wait();
            return Ok(newest);
        }
        sleep_until_ns((now + POLL_NS).min(pacer.next_ns()));
    }
}

/// Logs the arm's latched reflexes `flags` (and the contacts of a collision).
pub(crate) fn log_reflex(arm: &FakeArm, flags: u32) {
    let names = shm_types::error_flags::Names(flags);
    match arm.collision() {
        Some(contacts) => tracing::warn!(flags = %names, contacts, "reflex"),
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
