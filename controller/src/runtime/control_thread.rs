//! The 1 kHz thread: nothing but control. Each poll takes the newest arm state (older ones are
//! skipped and counted), runs the state machine, sends the torque command, and hands events,
//! snapshots and finished motions to the non-real-time thread through preallocated
//! single-producer single-consumer queues. No logging, formatting, locks or allocation here; the
//! only system calls are the IPC's (and iceoryx2 0.10 allocates one handle per loaned sample,
//! which no 0.10 API avoids: `tests/tests/allocation.rs` pins that to exactly one per command).

use super::event_handover::EventHandover;
use super::liveness::Liveness;
use crate::state_machine::{Command, ControlStateMachine, Event, Events, Motion, Snapshot};
use heapless::spsc::{Consumer, Producer, Queue};
use node::LatencyReport;
use shm_types::{ArmState, Rejection, TorqueCommand, monotonic_now_ns};

/// Capacity of the queue of commands to the control thread.
pub const COMMAND_QUEUE: usize = 8;
/// Capacity of the queue of events from it.
pub const EVENT_QUEUE: usize = 128;
/// Capacity of the queue of snapshots from it (the newest matter; a full queue drops one).
pub const SNAPSHOT_QUEUE: usize = 8;
/// Capacity of the queue of motions to free off the control path.
pub const RETIRED_QUEUE: usize = 8;
/// A snapshot at least this often, whether states come or not (and on every poll with events),
/// ns: the io side shows the control thread's own report, never an old one restamped.
pub const SNAPSHOT_PERIOD_NS: u64 = 10_000_000;
/// How long a recovery may wait for a healthy arm, ns. Then it is refused: whoever asked
/// hears, and an arm healthy much later (recovered from the robot's own panel, say) is never
/// taken over on a request long past. Five times what a Panda's automatic error recovery and
/// the fault brake before it take together.
pub const RECOVERY_TIMEOUT_NS: u64 = 5_000_000_000;

/// The arm as the control thread sees it: the newest valid state, and a place for commands.
pub trait ArmLink {
    /// Why the link failed.
    type Error;
    /// The newest valid state since the last call, if any.
    fn latest(&mut self) -> Result<Option<ArmState>, Self::Error>;
    /// States rejected by validation so far, and the last reason.
    fn rejected(&self) -> (u64, Option<Rejection>);
    /// Valid states skipped for a newer one so far.
    fn skipped(&self) -> u64;
    /// Sends a command.
    fn send(&mut self, command: TorqueCommand) -> Result<(), Self::Error>;
}

/// The four queues between the threads, allocated once, and the control thread's liveness.
pub struct Queues {
    /// The control thread's beat and blocking call.
    pub liveness: Liveness,
    /// Commands to the control thread.
    pub commands: Queue<Command, COMMAND_QUEUE>,
    /// Events from it.
    pub events: Queue<Event, EVENT_QUEUE>,
    /// Snapshots from it.
    pub snapshots: Queue<Snapshot, SNAPSHOT_QUEUE>,
    /// Motions to free.
    pub retired: Queue<Motion, RETIRED_QUEUE>,
}

impl Queues {
    /// Empty queues, on the heap (they are a few tens of kB).
    pub fn new() -> Box<Self> {
        Box::new(Self {
            liveness: Liveness::default(),
            commands: Queue::new(),
            events: Queue::new(),
            snapshots: Queue::new(),
            retired: Queue::new(),
        })
    }

    /// Splits into the control thread's ends and the other thread's ends.
    pub fn split(&mut self) -> (RtEnds<'_>, IoEnds<'_>) {
        let (command_tx, command_rx) = self.commands.split();
        let (event_tx, event_rx) = self.events.split();
        let (snapshot_tx, snapshot_rx) = self.snapshots.split();
        let (retired_tx, retired_rx) = self.retired.split();
        let liveness = &self.liveness;
        (
            RtEnds {
                liveness,
                commands: command_rx,
                events: EventHandover::new(event_tx),
                snapshots: snapshot_tx,
                retired: retired_tx,
            },
            IoEnds {
                liveness,
                commands: command_tx,
                events: event_rx,
                snapshots: snapshot_rx,
                retired: retired_rx,
            },
        )
    }
}

/// The control thread's ends of the queues.
pub struct RtEnds<'q> {
    liveness: &'q Liveness,
    commands: Consumer<'q, Command>,
    events: EventHandover<'q>,
    snapshots: Producer<'q, Snapshot>,
    retired: Producer<'q, Motion>,
}

/// The non-real-time thread's ends of the queues.
pub struct IoEnds<'q> {
    /// The control thread's beat and blocking call.
    pub liveness: &'q Liveness,
    /// Commands to the control thread.
    pub commands: Producer<'q, Command>,
    /// Events from it.
    pub events: Consumer<'q, Event>,
    /// Snapshots from it.
    pub snapshots: Consumer<'q, Snapshot>,
    /// Motions to free.
    pub retired: Consumer<'q, Motion>,
}

/// Counters of the control thread, read when it stops.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ControlCounters {
    /// States answered.
    pub cycles: u64,
    /// Events dropped for a full queue (never expected; counted, not blocked on): ordinary
    /// ones, and vital ones beyond the backlog ([`super::event_handover`]).
    pub events_dropped: u64,
    /// Snapshots that found the queue full.
    pub snapshots_dropped: u64,
    /// Motions freed on this thread because their queue was full.
    pub freed_here: u64,
}

/// A test instrument: set to N, the control thread busy-waits N us after computing each command
/// and before sending it, a slow controller for the tests that judge real-time runs to catch
/// (`tests/tests/hil_run.rs`). Read once, when the thread is made; never set on a robot.
pub const PAD_COMPUTE_ENV: &str = "IGRASP_TEST_PAD_COMPUTE_US";

/// The control thread's state.
pub struct ControlThread<'q> {
    machine: ControlStateMachine,
    ends: RtEnds<'q>,
    last_state_ns: Option<u64>,
    rejected_seen: u64,
    pending_retired: Option<Motion>,
    /// The events of the current cycle (one buffer, reused).
    events: Events,
    counters: ControlCounters,
    /// Arm state published -> torque command sent: the controller's share of the 1 ms budget.
    reaction: LatencyReport,
    /// Time from receipt of a state to the command, ns.
    compute: LatencyReport,
    /// The state machine asked the arm to recover (`Event::RecoverArm`) since the last
    /// [`ControlThread::take_recovery_request`].
    recovery_requested: bool,
    /// When the recovery the state machine waits for was asked, host ns.
    recovery_asked_ns: Option<u64>,
    /// When the last snapshot was taken, host ns.
    last_snapshot_ns: u64,
    /// Busy-wait before each send, ns ([`PAD_COMPUTE_ENV`]; 0 but in tests).
    pad_ns: u64,
}

impl<'q> ControlThread<'q> {
    /// A control thread running `machine`.
    pub fn new(machine: ControlStateMachine, ends: RtEnds<'q>) -> Self {
        Self {
            machine,
            ends,
            last_state_ns: None,
            rejected_seen: 0,
            pending_retired: None,
            events: Events::new(),
            counters: ControlCounters::default(),
            reaction: LatencyReport::new("state->command"),
            compute: LatencyReport::new("compute"),
            recovery_requested: false,
            recovery_asked_ns: None,
            last_snapshot_ns: 0,
            pad_ns: std::env::var(PAD_COMPUTE_ENV)
                .ok()
                .and_then(|v| v.parse::<u64>().ok())
                .map_or(0, |us| us.saturating_mul(1000)),
        }
    }

    /// One poll at host time `now_ns`: true when a state was answered. Allocation-free apart
    /// from the link's own sends.
    pub fn poll<L: ArmLink>(&mut self, link: &mut L, now_ns: u64) -> Result<bool, L::Error> {
        self.ends.liveness.beat(now_ns);
        // Vital events held back by a full queue go first.
        self.emit(&[]);
        while let Some(command) = self.ends.commands.dequeue() {
            let asked_ns = match command {
                Command::Recover { asked_ns, .. } => Some(asked_ns),
                _ => None,
            };
            let events = self.machine.apply(command);
            if events.iter().any(|e| matches!(e, Event::RecoverArm { .. })) {
                self.recovery_requested = true;
                self.recovery_asked_ns = asked_ns;
            }
            self.emit(&events);
        }
        if !self.machine.recovery_pending() {
            // Cancelled by a stop behind it: no backend carries it out.
            self.recovery_requested = false;
        }
        // Before the state: one that comes after a long block (a connect) is too late.
        self.expire_recovery(now_ns);
        let state = link.latest()?;
        let (rejected, why) = link.rejected();
        if rejected > self.rejected_seen {
            self.rejected_seen = rejected;
            let events = self
                .machine
                .on_invalid_state(why.unwrap_or(Rejection::UnknownCode {
                    field: "arm",
                    value: 0,
                }));
            self.emit(&events);
        }
        let answered = match state {
            Some(state) => {
                let received_ns = monotonic_now_ns();
                self.last_state_ns = Some(received_ns);
                self.events.clear();
                let command = self.machine.command_into(&state, &mut self.events);
                if let Some(mut command) = command {
                    while self.pad_ns > 0 && monotonic_now_ns() < received_ns + self.pad_ns {
                        core::hint::spin_loop();
                    }
                    command.published_ns = monotonic_now_ns();
                    link.send(command)?;
                    self.reaction
                        .record_since(state.published_ns, command.published_ns);
                    self.compute.record_since(received_ns, command.published_ns);
                }
                // The external-torque estimate only matters from the next cycle on: after the send.
                self.machine.observe_into(&state, &mut self.events);
                self.counters.cycles += 1;
                // The snapshot first: the other thread, seeing an event, finds the state after it.
                if !self.events.is_empty() {
                    self.snapshot();
                }
                self.ends.events.send(&self.events);
                true
            }
            None => {
                if let Some(last) = self.last_state_ns {
                    let events = self.machine.on_silence(now_ns.saturating_sub(last));
                    self.emit(&events);
                }
                false
            }
        };
        if now_ns.saturating_sub(self.last_snapshot_ns) >= SNAPSHOT_PERIOD_NS {
            self.snapshot();
        }
        self.hand_back_retired();
        Ok(answered)
    }

    /// Refuses a recovery that has waited [`RECOVERY_TIMEOUT_NS`] for a healthy arm.
    fn expire_recovery(&mut self, now_ns: u64) {
        let Some(asked_ns) = self.recovery_asked_ns else {
            return;
        };
        if !self.machine.recovery_pending() {
            self.recovery_asked_ns = None;
        } else if now_ns.saturating_sub(asked_ns) > RECOVERY_TIMEOUT_NS {
            self.recovery_impossible("the arm was not healthy within 5 s of the request");
        }
    }

    /// Hands `events` on, after a snapshot of the state they leave (when there are any).
    fn emit(&mut self, events: &[Event]) {
        if !events.is_empty() {
            self.snapshot();
        }
        self.ends.events.send(events);
    }

    fn snapshot(&mut self) {
        let taken_ns = monotonic_now_ns();
        self.last_snapshot_ns = taken_ns;
        let snapshot = Snapshot {
            rejected_states: self.rejected_seen,
            taken_ns,
            ..self.machine.snapshot()
        };
        if self.ends.snapshots.enqueue(snapshot).is_err() {
            self.counters.snapshots_dropped += 1;
        }
    }

    /// Passes finished motions to the other thread to free. A full queue keeps one back for the
    /// next poll; only beyond that is one freed here (counted: it never happens in practice).
    fn hand_back_retired(&mut self) {
        if let Some(m) = self.pending_retired.take()
            && let Err(m) = self.ends.retired.enqueue(m)
        {
            self.pending_retired = Some(m);
            return;
        }
        while let Some(m) = self.machine.take_retired() {
            if let Err(m) = self.ends.retired.enqueue(m) {
                if self.pending_retired.is_none() {
                    self.pending_retired = Some(m);
                } else {
                    self.counters.freed_here += 1;
                    drop(m);
                }
            }
        }
    }

    /// Whether the state machine has asked the arm to recover, and the request was neither
    /// taken nor refused since.
    pub fn recovery_requested(&self) -> bool {
        self.recovery_requested
    }

    /// Whether the state machine asked the arm to recover since the last call: the very moment
    /// it did, on this thread (a backend that owns the robot's connection carries it out here,
    /// with no other thread in between to delay it past a later fault). The request's
    /// [`RECOVERY_TIMEOUT_NS`] still counts from its arrival, however long the robot's own
    /// recovery takes (that call has a deadline of its own, within it).
    pub fn take_recovery_request(&mut self) -> bool {
        core::mem::take(&mut self.recovery_requested)
    }

    /// The arm cannot carry out the recovery asked for (`why`, told whoever asked): see
    /// [`ControlStateMachine::recovery_impossible`]. A request not yet taken is withdrawn, so
    /// no backend carries out a refused recovery. Allocation-free.
    pub fn recovery_impossible(&mut self, why: &'static str) {
        self.recovery_requested = false;
        self.recovery_asked_ns = None;
        let events = self.machine.recovery_impossible(why);
        self.emit(&events);
    }

    /// The control thread's beat and blocking call, as the other thread sees them.
    pub fn liveness(&self) -> &'q Liveness {
        self.ends.liveness
    }

    /// The robot did not answer `call` within its deadline (its connection was cut): the
    /// fault, latched as [`ControlStateMachine::raise_found`] does.
    pub fn robot_not_answering(&mut self, call: super::RobotCall) {
        let mut f =
            crate::state_machine::FaultRecord::plain(shm_types::FaultCode::RobotNotAnswering);
        f.limit = call.deadline_ns() as f64 * 1e-6;
        f.call = Some(call);
        let mut events = Events::new();
        self.machine.raise_found(f, &mut events);
        self.emit(&events);
    }

    /// See [`ControlStateMachine::rebase`].
    pub fn rebase(&mut self) {
        self.machine.rebase();
    }

    /// See [`ControlStateMachine::command_not_sent`].
    pub fn command_not_sent(&mut self) {
        self.machine.command_not_sent();
    }

    /// See [`ControlStateMachine::load_taken`].
    pub fn load_taken(&mut self, change: crate::state_machine::LoadChange) {
        self.machine.load_taken(change);
    }

    /// The state machine (for tests and the final report).
    pub fn machine(&self) -> &ControlStateMachine {
        &self.machine
    }

    /// Counters so far.
    pub fn counters(&self) -> ControlCounters {
        ControlCounters {
            events_dropped: self.ends.events.dropped(),
            ..self.counters
        }
    }

    /// The latency series (state published -> command sent; state received -> command sent).
    pub fn reports(&self) -> (&LatencyReport, &LatencyReport) {
        (&self.reaction, &self.compute)
    }

    /// Ends the thread: its counters and latency series.
    pub fn finish(self) -> (ControlCounters, LatencyReport, LatencyReport) {
        (self.counters(), self.reaction, self.compute)
    }
}

#[cfg(test)]
mod tests;
