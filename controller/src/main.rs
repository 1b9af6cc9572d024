//! The controller process: answers every arm state with a torque command.

use clap::Parser;
use controller::ControlLoop;
use core::time::Duration;
use shm_types::ipc::Poller;
use shm_types::process::{CommonArgs, Process, ProcessError, exit_with};
use shm_types::{
    ArmState, LatencyReport, LatencyTrail, MotionRequest, MotionState, MotionStatus, Stage, Text,
    TorqueCommand, monotonic_now_ns,
};
use std::process::ExitCode;

/// The 1 kHz Panda joint-impedance controller.
#[derive(Parser)]
#[command(version)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
}

fn main() -> ExitCode {
    exit_with(run(&Args::parse()))
}

fn run(args: &Args) -> Result<(), ProcessError> {
    let p = Process::start("controller", &args.common)?;
    let mut states = p.ipc.subscriber::<ArmState>()?;
    let torques = p.ipc.publisher::<TorqueCommand>()?;
    let mut requests = p.ipc.subscriber::<MotionRequest>()?;
    let statuses = p.ipc.publisher::<MotionStatus>()?;
    let applied = controller::realtime::apply(&p.config.controller)
        .map_err(|e| ProcessError::Other(e.to_string()))?;
    if !applied.is_empty() {
        tracing::info!(settings = ?applied, "real-time");
    }
    // The arm is the clock: poll for its next state, sleeping between polls unless configured
    // to busy-poll.
    let mut poller = Poller::new(Duration::from_micros(u64::from(
        p.config.controller.poll_period_us,
    )));
    let mut control =
        ControlLoop::new(&p.config).map_err(|e| ProcessError::Other(format!("arm model: {e}")))?;
    let mut last_state: Option<ArmState> = None;
    // Arm state published -> torque command published: the controller's share of the 1 ms budget.
    let mut reaction = LatencyReport::new("state->command");
    p.ready();

    while poller.next(&p.ipc) {
        while let Some(state) = states.receive()? {
            let mut command = control.process(&state);
            command.published_ns = monotonic_now_ns();
            torques.send(command)?;
            reaction.record_since(state.published_ns, command.published_ns);
            last_state = Some(*state);
        }
        while let Some(request) = requests.receive()? {
            let outcome = control.request(&request, last_state.as_ref());
            let mut trail: LatencyTrail = request.trail;
            trail.stamp(Stage::MotionAccepted);
            let (state, reason) = match outcome.failure {
                None => (MotionState::Done, shm_types::FailureReason::None),
                Some(reason) => (MotionState::Failed, reason),
            };
            tracing::info!(
                request = outcome.request_id,
                ?state,
                ?reason,
                detail = outcome.detail,
                "motion request"
            );
            statuses.send(MotionStatus {
                request_id: outcome.request_id,
                stamp_ns: monotonic_now_ns(),
                progress: 1.0,
                trail,
                state: state as u8,
                reason: reason as u8,
                detail: Text::new(outcome.detail),
                ..Default::default()
            })?;
        }
    }
    tracing::info!(states = %states.gate(), requests = %requests.gate(), "stopped");
    tracing::info!("latency {reaction}");
    Ok(())
}
