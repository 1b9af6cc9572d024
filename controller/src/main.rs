//! The controller process: answers every arm state with a torque command and executes motion
//! requests planned on a separate thread.

use clap::Parser;
use controller::planning::Planning;
use controller::{ControlEvent, ControlLoop, Motion};
use core::time::Duration;
use shm_types::ipc::{Poller, Publisher};
use shm_types::process::{CommonArgs, Process, ProcessError, exit_with};
use shm_types::{
    ArmState, FailureReason, GripperAction, GripperCommand, LatencyReport, LatencyTrail,
    MotionKind, MotionRequest, MotionState, MotionStatus, Stage, Text, TorqueCommand,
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

fn main() -> ExitCode {
    exit_with(run(&Args::parse()))
}

fn status(
    out: &Publisher<MotionStatus>,
    request_id: u64,
    state: MotionState,
    reason: FailureReason,
    detail: &str,
    mut trail: LatencyTrail,
) -> Result<(), ProcessError> {
    let stage = match state {
        MotionState::Running => Stage::MotionStarted,
        _ => Stage::MotionDone,
    };
    trail.stamp(stage);
    tracing::info!(request = request_id, ?state, ?reason, detail, "motion");
    let progress = if state == MotionState::Running {
        0.0
    } else {
        1.0
    };
    out.send(MotionStatus {
        request_id,
        stamp_ns: monotonic_now_ns(),
        progress,
        trail,
        state: state as u8,
        reason: reason as u8,
        detail: Text::new(detail),
        ..Default::default()
    })?;
    Ok(())
}

/// The stamps of a request in flight (default if unknown).
fn trail_of(trails: &[(u64, LatencyTrail)], request_id: u64) -> LatencyTrail {
    trails
        .iter()
        .find(|(r, _)| *r == request_id)
        .map_or_else(LatencyTrail::default, |(_, t)| *t)
}

/// The stamps of a request that has ended, forgetting it.
fn take_trail(trails: &mut Vec<(u64, LatencyTrail)>, request_id: u64) -> LatencyTrail {
    let trail = trail_of(trails, request_id);
    trails.retain(|(r, _)| *r != request_id);
    trail
}

fn run(args: &Args) -> Result<(), ProcessError> {
    let p = Process::start("controller", &args.common)?;
    let mut states = p.ipc.subscriber::<ArmState>()?;
    let torques = p.ipc.publisher::<TorqueCommand>()?;
    let mut requests = p.ipc.subscriber::<MotionRequest>()?;
    let statuses = p.ipc.publisher::<MotionStatus>()?;
    let gripper = p.ipc.publisher::<GripperCommand>()?;
    let model_error =
        |e: controller::model::ModelError| ProcessError::Other(format!("arm model: {e}"));
    let planning = Planning::spawn(&p.config).map_err(|e| ProcessError::Other(e.to_string()))?;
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
    let mut control = ControlLoop::new(&p.config).map_err(model_error)?;
    let mut last_state: Option<ArmState> = None;
    let mut trails: Vec<(u64, LatencyTrail)> = Vec::with_capacity(16);
    let mut to_free: Option<Motion> = None;
    let mut next_gripper_id = 1;
    // Arm state published -> torque command published: the controller's share of the 1 ms budget.
    let mut reaction = LatencyReport::new("state->command");
    p.ready();

    while poller.next(&p.ipc) {
        while let Some(state) = states.receive()? {
            let (mut command, event) = control.process(&state);
            command.published_ns = monotonic_now_ns();
            torques.send(command)?;
            reaction.record_since(state.published_ns, command.published_ns);
            last_state = Some(*state);
            match event {
                Some(ControlEvent::Started { request_id }) => status(
                    &statuses,
                    request_id,
                    MotionState::Running,
                    FailureReason::None,
                    "started",
                    trail_of(&trails, request_id),
                )?,
                Some(ControlEvent::Gripper {
                    width_m, force_n, ..
                }) => {
                    gripper.send(GripperCommand {
                        command_id: next_gripper_id,
                        width_m,
                        force_n,
                        action: GripperAction::Grasp as u8,
                        ..Default::default()
                    })?;
                    next_gripper_id += 1;
                }
                Some(ControlEvent::Finished { request_id }) => {
                    status(
                        &statuses,
                        request_id,
                        MotionState::Done,
                        FailureReason::None,
                        "done",
                        take_trail(&mut trails, request_id),
                    )?;
                }
                Some(ControlEvent::NotReached {
                    request_id,
                    error_rad,
                }) => {
                    let detail =
                        format!("arm did not reach the goal (joint error {error_rad:.3} rad)");
                    status(
                        &statuses,
                        request_id,
                        MotionState::Failed,
                        FailureReason::ControllerFault,
                        &detail,
                        take_trail(&mut trails, request_id),
                    )?;
                }
                None => {}
            }
        }
        // Freeing a finished plan is the planning thread's job.
        if to_free.is_none() {
            to_free = control.take_retired();
        }
        if let Some(m) = to_free.take() {
            to_free = planning.retire(m);
        }
        while let Some(request) = requests.receive()? {
            let mut trail = request.trail;
            trail.stamp(Stage::MotionAccepted);
            match (request.kind(), &last_state) {
                (Ok(MotionKind::Stop), _) => {
                    if let Some(stopped) = control.stop(last_state.as_ref()) {
                        status(
                            &statuses,
                            stopped.request_id,
                            MotionState::Failed,
                            FailureReason::Preempted,
                            "stopped",
                            stopped.trail,
                        )?;
                        to_free = to_free.or(Some(stopped));
                    }
                    status(
                        &statuses,
                        request.request_id,
                        MotionState::Done,
                        FailureReason::None,
                        "holding",
                        trail,
                    )?;
                }
                (_, None) => status(
                    &statuses,
                    request.request_id,
                    MotionState::Failed,
                    FailureReason::ControllerFault,
                    "no arm state yet",
                    trail,
                )?,
                (_, Some(s)) => {
                    if planning.submit(*request, s.q) {
                        trails.push((request.request_id, trail));
                    } else {
                        status(
                            &statuses,
                            request.request_id,
                            MotionState::Failed,
                            FailureReason::Rejected,
                            "planning queue full",
                            trail,
                        )?;
                    }
                }
            }
        }
        while let Some(result) = planning.poll() {
            match result {
                Ok(motion) => {
                    if let Some(old) = control.start(motion) {
                        status(
                            &statuses,
                            old.request_id,
                            MotionState::Failed,
                            FailureReason::Preempted,
                            "superseded",
                            old.trail,
                        )?;
                        // Freed on the planning thread; kept for the next cycle if its queue is full.
                        if let Some(back) = planning.retire(old) {
                            to_free = to_free.or(Some(back));
                        }
                    }
                }
                Err(f) => {
                    let trail = take_trail(&mut trails, f.request_id);
                    status(
                        &statuses,
                        f.request_id,
                        MotionState::Failed,
                        f.reason,
                        &f.detail,
                        trail,
                    )?;
                }
            }
        }
    }
    tracing::info!(states = %states.gate(), requests = %requests.gate(), "stopped");
    tracing::info!("latency {reaction}");
    Ok(())
}
