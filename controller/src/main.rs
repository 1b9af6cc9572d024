//! The controller process: answers every arm state with a torque command.

use clap::Parser;
use controller::ControlLoop;
use core::time::Duration;
use shm_types::process::{CommonArgs, Process, ProcessError, exit_with};
use shm_types::{
    ArmState, LatencyTrail, MotionRequest, MotionState, MotionStatus, Stage, Text, TorqueCommand,
    monotonic_now_ns,
};
use std::process::ExitCode;

/// The 1 kHz Panda joint-impedance controller.
#[derive(Parser)]
#[command(version)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
}

/// Poll period while waiting for the next arm state (the arm is the clock).
const POLL: Duration = Duration::from_micros(50);

fn main() -> ExitCode {
    exit_with(run(&Args::parse()))
}

fn run(args: &Args) -> Result<(), ProcessError> {
    let p = Process::start("controller", &args.common)?;
    let mut states = p.ipc.subscriber::<ArmState>()?;
    let torques = p.ipc.publisher::<TorqueCommand>()?;
    let mut requests = p.ipc.subscriber::<MotionRequest>()?;
    let statuses = p.ipc.publisher::<MotionStatus>()?;
    let mut control = ControlLoop::new(&p.config);
    let mut last_state: Option<ArmState> = None;
    p.ready();

    while p.ipc.wait(POLL) {
        while let Some(state) = states.receive()? {
            let mut command = control.process(&state);
            command.published_ns = monotonic_now_ns();
            torques.send(command)?;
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
    Ok(())
}
