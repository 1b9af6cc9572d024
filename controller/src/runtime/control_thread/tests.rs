//! The control thread's own rule around the state machine: a recovery waits for a healthy arm
//! at most [`RECOVERY_TIMEOUT_NS`].

use super::*;
use crate::runtime::{VITAL_BACKLOG, VITAL_EVENT_SLOTS};
use crate::state_machine::Refusal;
use igrasp_config::Config;
use robot_model::PANDA;
use shm_types::ControllerMode;

/// An arm whose states come, one cycle apart, only while it is `alive`.
struct SilentArm {
    state: ArmState,
    alive: bool,
}

impl ArmLink for SilentArm {
    type Error = core::convert::Infallible;
    fn latest(&mut self) -> Result<Option<ArmState>, Self::Error> {
        if !self.alive {
            return Ok(None);
        }
        self.state.seq += 1;
        self.state.robot_time_ns += PANDA.interface.control_period_ns;
        self.state.published_ns = monotonic_now_ns();
        Ok(Some(self.state))
    }
    fn rejected(&self) -> (u64, Option<Rejection>) {
        (0, None)
    }
    fn skipped(&self) -> u64 {
        0
    }
    fn send(&mut self, _: TorqueCommand) -> Result<(), Self::Error> {
        Ok(())
    }
}

#[test]
fn a_recovery_that_finds_no_healthy_arm_within_5_s_of_its_request_is_refused_and_withdrawn() {
    let mut queues = Queues::new();
    let (mut thread, mut io, mut arm) = thread_at_ready(&mut queues);
    // The host clock, as the real loop passes it (the silence is measured against it).
    let ms = 1_000_000;
    let mut now = monotonic_now_ns();
    for _ in 0..3 {
        poll(&mut thread, &mut arm, &mut now, ms);
    }
    // Silent far beyond the time-out, whatever the host did to this test meanwhile.
    arm.alive = false;
    poll(&mut thread, &mut arm, &mut now, 10_000 * ms);
    assert_eq!(
        thread.machine().mode(),
        ControllerMode::Fault,
        "the arm is lost"
    );
    let recover = |request_id, asked_ns| Command::Recover {
        request_id,
        faults_seen: 1,
        asked_ns,
    };
    let why = "the arm was not healthy within 5 s of the request";
    let refused = |request_id| Event::Refused {
        request_id,
        why: Refusal::RecoveryImpossible { why },
    };

    // Asked while the arm is silent: it waits 5 s, then is refused.
    io.commands.enqueue(recover(7, now)).unwrap();
    poll(&mut thread, &mut arm, &mut now, ms);
    assert!(thread.recovery_requested());
    poll(&mut thread, &mut arm, &mut now, RECOVERY_TIMEOUT_NS - ms);
    assert!(thread.recovery_requested(), "not refused before its time");
    poll(&mut thread, &mut arm, &mut now, ms);
    assert!(
        !thread.recovery_requested(),
        "withdrawn: no backend carries it out"
    );
    assert!(drain(&mut io).contains(&refused(7)));

    // The arm back and healthy: it is not taken over on the refused request.
    arm.alive = true;
    for _ in 0..100 {
        poll(&mut thread, &mut arm, &mut now, ms);
    }
    assert_eq!(thread.machine().mode(), ControllerMode::Fault);

    // Asked, and heard by this thread only 6 s later (after a blocking connect, say), when the
    // arm is healthy: too late all the same.
    io.commands.enqueue(recover(8, now)).unwrap();
    poll(&mut thread, &mut arm, &mut now, 6_000 * ms);
    assert!(drain(&mut io).contains(&refused(8)));
    assert_eq!(thread.machine().mode(), ControllerMode::Fault);

    // Heard in time, one recovers this arm.
    io.commands.enqueue(recover(9, now)).unwrap();
    poll(&mut thread, &mut arm, &mut now, ms);
    assert_eq!(thread.machine().mode(), ControllerMode::Holding);
    assert!(!drain(&mut io).contains(&refused(9)));
}

#[test]
fn a_stop_answer_and_a_fault_reach_the_other_thread_however_full_the_event_queue_is() {
    let mut queues = Queues::new();
    let (mut thread, mut io, mut arm) = thread_at_ready(&mut queues);
    let ms = 1_000_000;
    let mut now = monotonic_now_ns();
    // The other thread reads nothing: resumes answered one by one fill the queue and the
    // backlog of answers.
    for request_id in 0..2 * (EVENT_QUEUE + VITAL_BACKLOG) as u64 {
        if io.commands.enqueue(Command::Resume { request_id }).is_err() {
            poll(&mut thread, &mut arm, &mut now, ms);
        }
    }
    assert!(thread.counters().events_dropped > 0, "the queue is full");
    // Stops and faults, many more than the slots kept for them.
    for _ in 0..2 * VITAL_EVENT_SLOTS {
        io.commands.enqueue(Command::Stop).unwrap();
        poll(&mut thread, &mut arm, &mut now, ms);
    }
    arm.state.error_flags = shm_types::error_flags::COLLISION;
    poll(&mut thread, &mut arm, &mut now, ms);
    assert_eq!(thread.machine().mode(), ControllerMode::Fault);
    let mut seen = drain(&mut io);
    // What was held back follows at the next polls.
    for _ in 0..2 * VITAL_EVENT_SLOTS {
        poll(&mut thread, &mut arm, &mut now, ms);
        seen.extend(drain(&mut io));
    }
    let stops = seen
        .iter()
        .filter(|e| matches!(e, Event::Stopped { .. }))
        .count();
    assert!(stops >= 1, "no stop answered among {} events", seen.len());
    let faults: Vec<_> = seen
        .iter()
        .filter(|e| matches!(e, Event::Faulted { .. }))
        .collect();
    assert_eq!(faults.len(), 1, "among {} events", seen.len());
    // The last of the stops is answered after every stop sent.
    let last_stop = seen
        .iter()
        .rposition(|e| matches!(e, Event::Stopped { .. }));
    let last_resume = seen
        .iter()
        .rposition(|e| matches!(e, Event::Resumed { .. }));
    assert!(last_stop > last_resume, "{last_stop:?} {last_resume:?}");
}

/// A control thread on `queues` with the default configuration, and an arm at the ready pose.
fn thread_at_ready(queues: &mut Queues) -> (ControlThread<'_>, IoEnds<'_>, SilentArm) {
    let config = Config::defaults().unwrap();
    let (rt, io) = queues.split();
    let thread = ControlThread::new(ControlStateMachine::new(&config).unwrap(), rt);
    let arm = SilentArm {
        state: ArmState {
            q: PANDA.ready_q_rad,
            control_command_success_rate: 1.0,
            ..Default::default()
        },
        alive: true,
    };
    (thread, io, arm)
}

/// One poll, `after_ns` after the last on the host clock `now`.
fn poll(thread: &mut ControlThread, arm: &mut SilentArm, now: &mut u64, after_ns: u64) {
    *now += after_ns;
    thread.poll(arm, *now).unwrap();
}

fn drain(io: &mut IoEnds) -> Vec<Event> {
    core::iter::from_fn(|| io.events.dequeue()).collect()
}
