//! The Franka Hand over its own protocol. Its commands block until the fingers stop, so they
//! run on a thread of their own; a second thread reads the hand's state stream into an atomic
//! the 1 kHz callback reads without a lock, and carries out Stop (which must not wait behind a
//! grasp; a command sent before it is never started after it). A lost hand is reconnected, homed only the first
//! time (homing opens the fingers: it would drop what they hold), and reads as holding nothing
//! until it reports again.

use super::state_bridge::HandReading;
use crate::runtime::{CallSlot, RobotCall};
use core::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use crossbeam_channel::{Receiver, RecvTimeoutError, Sender};
use franka::{FrankaResult, Gripper};
use shm_types::{GripperAction, GripperCommand};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

/// The hand's last reported state, shared with the control thread: the width (as f32 bits),
/// the grasp bit and whether the hand is heard in one word, so a reading never mixes two
/// reports. Not heard until its first state.
#[derive(Debug)]
pub struct HandShared {
    word: AtomicU64,
    /// The last grasp command was answered unsuccessful (reset by the next command).
    grasp_failed: AtomicBool,
    /// Stops asked for so far; each queued command carries the count at its sending, and one
    /// sent before a later stop is dropped, never started after it.
    stops: AtomicU64,
    /// The command thread's blocking call to the hand (connect, homing, move, grasp).
    pub command_call: CallSlot,
    /// The state thread's blocking call to the hand (stop).
    pub stop_call: CallSlot,
}

/// The grasp bit of [`HandShared`]'s word.
const GRASPED_BIT: u64 = 1 << 32;
/// The bit of [`HandShared`]'s word set while the hand is not heard.
const UNHEARD_BIT: u64 = 1 << 33;

impl Default for HandShared {
    fn default() -> Self {
        Self {
            word: AtomicU64::new(UNHEARD_BIT),
            grasp_failed: AtomicBool::new(false),
            stops: AtomicU64::new(0),
            command_call: CallSlot::default(),
            stop_call: CallSlot::default(),
        }
    }
}

impl HandShared {
    /// The last reading (lock-free, allocation-free): holding an object needs the hand's
    /// state to say so and the grasp's own answer not to have said otherwise.
    pub fn reading(&self) -> HandReading {
        let word = self.word.load(Ordering::Relaxed);
        HandReading {
            width_m: f64::from(f32::from_bits(word as u32)),
            grasped: word & GRASPED_BIT != 0 && !self.grasp_failed.load(Ordering::Relaxed),
            heard: word & UNHEARD_BIT == 0,
        }
    }

    fn store(&self, width_m: f64, grasped: bool) {
        // Clamped into the hand's range: the arm state's validation must not refuse it.
        let width = width_m.clamp(0.0, 0.1) as f32;
        let bit = if grasped { GRASPED_BIT } else { 0 };
        self.word
            .store(u64::from(width.to_bits()) | bit, Ordering::Relaxed);
    }

    /// The hand is not heard: its width stays the last known, and whether it holds anything
    /// is unknown (no grasp check passes; a load held is not dropped).
    fn lost(&self) {
        let width = self.reading().width_m;
        self.store(width, false);
        self.word.fetch_or(UNHEARD_BIT, Ordering::Relaxed);
    }
}

/// Commands queued for the hand beyond this are refused (never expected: one grasp at a time).
const COMMAND_QUEUE: usize = 16;

/// The hand's client: queue commands with [`FciGripper::send`].
pub struct FciGripper {
    commands: Sender<(GripperCommand, u64)>,
    shared: Arc<HandShared>,
    stops: Sender<()>,
    /// Detached on drop: a hand that never answers would otherwise hold the exit (franka-rs's
    /// commands wait for their reply without a deadline).
    _thread: Option<JoinHandle<()>>,
    running: Arc<AtomicBool>,
}

impl FciGripper {
    /// Starts the hand's threads for the service at `address` (`host` or `host:port`),
    /// publishing its state into `shared`.
    pub fn spawn(address: String, shared: Arc<HandShared>, reconnect: Duration) -> Self {
        let (commands, command_rx) = crossbeam_channel::bounded(COMMAND_QUEUE);
        let (stops, stop_rx) = crossbeam_channel::bounded(COMMAND_QUEUE);
        let running = Arc::new(AtomicBool::new(true));
        let run = Arc::clone(&running);
        let hand = Arc::clone(&shared);
        let thread = std::thread::Builder::new()
            .name("gripper".into())
            .spawn(move || serve(&address, &hand, &command_rx, &stop_rx, &run, reconnect))
            .ok();
        Self {
            commands,
            shared,
            stops,
            _thread: thread,
            running,
        }
    }

    /// Queues `command` (a Stop overtakes whatever runs). False when the queue is full.
    pub fn send(&self, command: GripperCommand) -> bool {
        if command.action() == Ok(GripperAction::Stop) {
            self.shared.stops.fetch_add(1, Ordering::AcqRel);
            self.stops.try_send(()).is_ok()
        } else {
            let stops = self.shared.stops.load(Ordering::Acquire);
            self.commands.try_send((command, stops)).is_ok()
        }
    }
}

impl Drop for FciGripper {
    fn drop(&mut self) {
        self.running.store(false, Ordering::Relaxed);
    }
}

/// Connects, homes, and runs commands until `running` is cleared; a lost hand is reconnected.
fn serve(
    address: &str,
    shared: &HandShared,
    commands: &Receiver<(GripperCommand, u64)>,
    stops: &Receiver<()>,
    running: &AtomicBool,
    reconnect: Duration,
) {
    let mut outage_logged = false;
    let mut homed = false;
    while running.load(Ordering::Relaxed) {
        let connected = shared
            .command_call
            .during(RobotCall::GripperConnect, || Gripper::new(address));
        let gripper = match connected {
            Ok(g) => g,
            Err(e) => {
                if !outage_logged {
                    tracing::warn!(address, "cannot reach the gripper: {e}; retrying");
                    outage_logged = true;
                }
                std::thread::sleep(reconnect);
                continue;
            }
        };
        outage_logged = false;
        tracing::info!(address, "connected to the gripper");
        let connected = AtomicBool::new(true);
        let session = std::thread::scope(|scope| {
            scope.spawn(|| read_states(&gripper, shared, stops, running, &connected));
            let result = run_commands(&gripper, shared, commands, running, &connected, &mut homed);
            connected.store(false, Ordering::Relaxed);
            result
        });
        shared.lost();
        // What was asked of a hand that is gone is not carried out when it is back, maybe
        // minutes later, next to someone.
        let dropped = commands.try_iter().count() + stops.try_iter().count();
        if dropped > 0 {
            tracing::warn!(dropped, "gripper lost: queued commands dropped");
        }
        match session {
            Err(e) => tracing::warn!("lost the gripper: {e}"),
            Ok(()) if running.load(Ordering::Relaxed) => {
                tracing::warn!("lost the gripper's state stream")
            }
            Ok(()) => return,
        }
        std::thread::sleep(reconnect);
    }
}

/// Homes the hand the first time, then carries out queued commands in order.
fn run_commands(
    gripper: &Gripper,
    shared: &HandShared,
    commands: &Receiver<(GripperCommand, u64)>,
    running: &AtomicBool,
    connected: &AtomicBool,
    homed: &mut bool,
) -> FrankaResult<()> {
    let call = &shared.command_call;
    if !*homed {
        report(
            "homing",
            call.during(RobotCall::Homing, || gripper.homing()),
        )?;
        *homed = true;
    }
    while running.load(Ordering::Relaxed) && connected.load(Ordering::Relaxed) {
        let (c, stops_when_sent) = match commands.recv_timeout(Duration::from_millis(20)) {
            Ok(queued) => queued,
            Err(RecvTimeoutError::Timeout) => continue,
            Err(RecvTimeoutError::Disconnected) => return Ok(()),
        };
        if stops_when_sent != shared.stops.load(Ordering::Acquire) {
            tracing::info!("gripper stop: a command sent before it dropped");
            continue;
        }
        shared.grasp_failed.store(false, Ordering::Relaxed);
        let result = match c.action() {
            Ok(GripperAction::Move) => call.during(RobotCall::GripperMove, || {
                gripper.move_gripper(c.width_m, c.speed_m_per_s)
            }),
            Ok(GripperAction::Grasp) => call.during(RobotCall::Grasp, || {
                gripper.grasp(
                    c.width_m,
                    c.speed_m_per_s,
                    c.force_n,
                    c.epsilon_inner_m,
                    c.epsilon_outer_m,
                )
            }),
            Ok(GripperAction::Homing) => call.during(RobotCall::Homing, || gripper.homing()),
            Ok(GripperAction::Stop) => call.during(RobotCall::GripperStop, || gripper.stop()),
            Err(_) => continue,
        };
        if c.action() == Ok(GripperAction::Grasp) && matches!(result, Ok(false)) {
            shared.grasp_failed.store(true, Ordering::Relaxed);
        }
        report(action_name(&c), result)?;
    }
    Ok(())
}

/// A command's result: an unsuccessful one (a grasp that found nothing) is logged, a refused
/// one too; only a lost connection ends the session.
fn report(what: &str, result: FrankaResult<bool>) -> FrankaResult<()> {
    match result {
        Ok(true) => tracing::info!("gripper {what}: done"),
        Ok(false) => tracing::info!("gripper {what}: unsuccessful"),
        Err(franka::FrankaError::Command(e)) => tracing::warn!("gripper {what}: {e}"),
        Err(e) => return Err(e),
    }
    Ok(())
}

fn action_name(c: &GripperCommand) -> &'static str {
    match c.action() {
        Ok(GripperAction::Move) => "move",
        Ok(GripperAction::Grasp) => "grasp",
        Ok(GripperAction::Homing) => "homing",
        Ok(GripperAction::Stop) => "stop",
        Err(_) => "?",
    }
}

/// Reads the hand's state stream into `shared`, and stops the fingers when asked (the
/// commands sent before the stop are dropped by `run_commands`, by their stop count).
fn read_states(
    gripper: &Gripper,
    shared: &HandShared,
    stops: &Receiver<()>,
    running: &AtomicBool,
    connected: &AtomicBool,
) {
    while running.load(Ordering::Relaxed) && connected.load(Ordering::Relaxed) {
        if stops.try_recv().is_ok() {
            let stopped = shared
                .stop_call
                .during(RobotCall::GripperStop, || gripper.stop());
            if report("stop", stopped).is_err() {
                break;
            }
        }
        match gripper.read_once() {
            Ok(s) => shared.store(s.width, s.is_grasped),
            Err(e) => {
                tracing::warn!("gripper state: {e}");
                break;
            }
        }
    }
    connected.store(false, Ordering::Relaxed);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_unsuccessful_grasp_answer_overrules_a_state_that_says_grasped_and_a_lost_hand_is_unheard()
    {
        let shared = HandShared::default();
        assert!(!shared.reading().heard, "not heard before its first state");
        shared.store(0.031, true);
        assert!(shared.reading().heard);
        let r = shared.reading();
        assert!(r.grasped && (r.width_m - 0.031).abs() < 1e-6, "{r:?}");
        shared.grasp_failed.store(true, Ordering::Relaxed);
        assert!(!shared.reading().grasped);
        shared.grasp_failed.store(false, Ordering::Relaxed);
        shared.lost();
        let r = shared.reading();
        assert!(!r.grasped && !r.heard && (r.width_m - 0.031).abs() < 1e-6);
        shared.store(0.031, true);
        assert!(shared.reading().heard, "heard again with its next state");
    }
}
