//! The control thread over iceoryx2: its own node, the arm-state subscriber (quiet: the thread
//! must not log) and the torque publisher, the real-time settings, and the poll loop.

use super::control_thread::{ArmLink, ControlCounters, ControlThread, RtEnds};
use crate::state_machine::ControlStateMachine;
use core::sync::atomic::{AtomicBool, Ordering};
use core::time::Duration;
use igrasp_config::Config;
use node::LatencyReport;
use node::ipc::{Ipc, IpcError, Poller, Publisher, Subscriber};
use node::realtime::{self, RealtimeError};
use shm_types::{ArmState, Rejection, TorqueCommand, monotonic_now_ns};

/// The arm over shared memory.
pub struct ShmArm {
    states: Subscriber<ArmState>,
    torques: Publisher<TorqueCommand>,
}

impl ShmArm {
    /// Opens the arm's services on `ipc`.
    pub fn open(ipc: &Ipc) -> Result<Self, IpcError> {
        Ok(Self {
            states: ipc.subscriber::<ArmState>()?.quiet(),
            torques: ipc.publisher::<TorqueCommand>()?,
        })
    }
}

impl ArmLink for ShmArm {
    type Error = IpcError;

    fn latest(&mut self) -> Result<Option<ArmState>, IpcError> {
        self.states.receive_latest()
    }

    fn rejected(&self) -> (u64, Option<Rejection>) {
        let gate = self.states.gate();
        (gate.rejected(), gate.last_rejection())
    }

    fn skipped(&self) -> u64 {
        self.states.superseded()
    }

    fn send(&mut self, command: TorqueCommand) -> Result<(), IpcError> {
        self.torques.send(command).map(drop)
    }
}

/// Why the control thread stopped early.
#[derive(Debug, thiserror::Error)]
pub enum ControlThreadError {
    /// Its services could not be opened or used.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// A configured real-time setting was refused.
    #[error(transparent)]
    Realtime(#[from] RealtimeError),
}

/// What the control thread reports when it stops.
#[derive(Debug)]
pub struct ControlReport {
    /// Counters.
    pub counters: ControlCounters,
    /// States rejected by validation.
    pub rejected: u64,
    /// Valid states skipped for a newer one.
    pub skipped: u64,
    /// State published -> command sent.
    pub reaction: LatencyReport,
    /// State received -> command sent.
    pub compute: LatencyReport,
    /// Real-time settings applied.
    pub realtime: Vec<String>,
}

/// Runs the control thread until `running` is cleared. Call it on the thread that controls.
pub fn run_control_thread(
    config: &Config,
    machine: ControlStateMachine,
    ends: RtEnds<'_>,
    running: &AtomicBool,
) -> Result<ControlReport, ControlThreadError> {
    let ipc = Ipc::open_for_thread("controller_rt", &config.ipc)?;
    let mut arm = ShmArm::open(&ipc)?;
    let applied = realtime::apply(&config.controller)?;
    let mut thread = ControlThread::new(machine, ends);
    let mut poller = Poller::new(Duration::from_micros(u64::from(
        config.controller.poll_period_us,
    )));
    while running.load(Ordering::Relaxed) && poller.next(&ipc) {
        thread.poll(&mut arm, monotonic_now_ns())?;
    }
    let (rejected, _) = arm.rejected();
    let (counters, reaction, compute) = thread.finish();
    Ok(ControlReport {
        counters,
        rejected,
        skipped: arm.skipped(),
        reaction,
        compute,
        realtime: applied,
    })
}
