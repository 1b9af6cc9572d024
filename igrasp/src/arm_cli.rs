//! `igrasp arm status|point|home|stop|resume|recover`: what a person at the robot uses to check it
//! before a dialogue runs, talking to a running controller over its services (same
//! configuration and `IGRASP_IPC_PREFIX`). Every command prints one JSON object as its last line.

use controller::motion::POINT_HEIGHT_M;
use controller::state_machine::REST_VELOCITY_RAD_PER_S;
use node::ipc::{Ipc, IpcError, Subscriber};
use robot_model::{DOF, PANDA};
use serde_json::{Value, json};
use shm_types::{
    ControllerMode, ControllerState, FaultCode, MotionKind, MotionRequest, MotionState,
    MotionStatus, Pose, StopRequest, monotonic_now_ns,
};
use std::time::{Duration, Instant};

/// How long a command waits for the controller to show itself.
pub const STATE_TIMEOUT: Duration = Duration::from_secs(3);
/// How long a motion may take before the command gives up waiting.
pub const MOTION_TIMEOUT: Duration = Duration::from_secs(60);
/// How long `stop` waits for the controller to report the arm at rest.
pub const STOP_TIMEOUT: Duration = Duration::from_secs(5);

/// What the command does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ArmAction {
    /// Print the controller's state.
    Status,
    /// Point at a base-frame position (m).
    Point {
        /// The position, base frame, m.
        at: [f64; 3],
    },
    /// Go to the home pose.
    Home,
    /// Stop and report the time to rest; the stop stays in force until a resume.
    Stop,
    /// Leave an operator's stop.
    Resume,
    /// Leave a fault.
    Recover,
}

/// Why a command could not be carried out (exit 1).
#[derive(Debug, thiserror::Error)]
pub enum ArmCliError {
    /// IPC failed.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// No controller answered.
    #[error(
        "no controller state within {0:?}: is the controller running with this configuration and IGRASP_IPC_PREFIX?"
    )]
    NoController(Duration),
    /// The request got no final status.
    #[error("request {0}: no final status within {1:?}")]
    NoStatus(u64, Duration),
    /// The stop reached no controller.
    #[error(
        "stop {0}: no controller received it (is the controller running with this configuration \
         and IGRASP_IPC_PREFIX?)"
    )]
    StopNotReceived(u64),
    /// The arm model did not load.
    #[error("arm model: {0}")]
    Model(#[from] robot_model::ModelError),
}

/// The result: the JSON to print and whether the request ended done.
#[derive(Debug)]
pub struct ArmReport {
    /// The JSON object.
    pub json: Value,
    /// Exit 0 when true.
    pub ok: bool,
}

/// A request id unique on this host for this run: the monotonic clock, ns.
fn fresh_id() -> u64 {
    monotonic_now_ns()
}

fn latest_state(
    sub: &mut Subscriber<ControllerState>,
    ipc: &Ipc,
    after_ns: u64,
) -> Result<ControllerState, ArmCliError> {
    let deadline = Instant::now() + STATE_TIMEOUT;
    let mut newest: Option<ControllerState> = None;
    while Instant::now() < deadline {
        while let Some(s) = sub.receive()? {
            newest = Some(s);
        }
        if let Some(s) = newest.filter(|s| s.stamp_ns >= after_ns) {
            return Ok(s);
        }
        if !ipc.wait(Duration::from_millis(5)) {
            break;
        }
    }
    Err(ArmCliError::NoController(STATE_TIMEOUT))
}

/// The first status of `request_id` (any, when `first`), else its final one, within `timeout`.
fn await_status(
    sub: &mut Subscriber<MotionStatus>,
    ipc: &Ipc,
    request_id: u64,
    first: bool,
    timeout: Duration,
) -> Result<MotionStatus, ArmCliError> {
    let deadline = Instant::now() + timeout;
    while Instant::now() < deadline {
        while let Some(s) = sub.receive()? {
            if s.request_id == request_id
                && (first || !matches!(s.state(), Ok(MotionState::Running)))
            {
                return Ok(s);
            }
        }
        if !ipc.wait(Duration::from_millis(2)) {
            break;
        }
    }
    Err(ArmCliError::NoStatus(request_id, timeout))
}

/// The mode, or `unresponsive` when the control thread's snapshot in `s` is older than
/// `stall_ns` now (the controller's `control_stall_timeout_ms`, past which it faults itself).
fn mode_name(s: &ControllerState, stall_ns: u64) -> &'static str {
    if control_age_ns(s) > stall_ns {
        return "unresponsive";
    }
    s.mode().map_or("unknown", ControllerMode::name)
}

/// How old the control thread's last snapshot is now, ns.
fn control_age_ns(s: &ControllerState) -> u64 {
    monotonic_now_ns().saturating_sub(s.control_stamp_ns)
}

fn fault_value(s: &ControllerState) -> Value {
    match s.fault() {
        Ok(FaultCode::None) | Err(_) => Value::Null,
        Ok(f) => Value::from(f.name()),
    }
}

fn status_json(s: &ControllerState, stall_ns: u64) -> Value {
    json!({
        "state": mode_name(s, stall_ns),
        "stopped": s.stopped == 1,
        "control_age_ms": control_age_ns(s) as f64 * 1e-6,
        "fault": fault_value(s),
        "fault_detail": s.detail.as_str(),
        "q": s.q_rad,
        "tcp_in_base": s.tcp_in_base_m,
        "gripper_width_m": s.gripper_width_m,
        "arm_seq": s.arm_seq,
        "arm_error_flags": s.arm_error_flags,
        "lost_states": s.lost_states,
        "rejected_states": s.rejected_states,
    })
}

/// Carries out `action` on node `ipc` with `config` (its home pose, and the controller's
/// stall time-out past which its state shows `unresponsive`).
pub fn run(
    ipc: &Ipc,
    action: ArmAction,
    wait: bool,
    speed_fraction: f64,
    config: &igrasp_config::Config,
) -> Result<ArmReport, ArmCliError> {
    let stall_ns = u64::from(config.controller.control_stall_timeout_ms) * 1_000_000;
    let home_q = &config.robot.home_q_rad;
    if action == ArmAction::Stop {
        // At once, whatever the controller's state shows (or whether it shows one).
        return stop(ipc, stall_ns);
    }
    let mut states = ipc.subscriber::<ControllerState>()?;
    let mut statuses = ipc.subscriber::<MotionStatus>()?;
    // The controller must be there before anything is sent.
    let before = latest_state(&mut states, ipc, 0)?;
    let (kind, target) = match action {
        ArmAction::Status => {
            return Ok(ArmReport {
                json: status_json(&before, stall_ns),
                ok: true,
            });
        }
        ArmAction::Stop => unreachable!("sent above"),
        ArmAction::Resume => (MotionKind::Resume, None),
        ArmAction::Recover => (MotionKind::Recover, None),
        ArmAction::Home => (MotionKind::GoHome, None),
        ArmAction::Point { at } => (MotionKind::PointAt, Some(at)),
    };
    let requests = ipc.publisher::<MotionRequest>()?;
    let request_id = fresh_id();
    requests.send(MotionRequest {
        request_id,
        target_in_base: Pose {
            translation_m: target.unwrap_or([0.0; 3]),
            ..Pose::IDENTITY
        },
        speed_fraction,
        kind: kind as u8,
        ..Default::default()
    })?;
    // Even without waiting for the end, wait for the controller to take the request: a sample
    // whose publisher is gone before the subscriber connected is never delivered.
    let status = await_status(&mut statuses, ipc, request_id, !wait, MOTION_TIMEOUT)?;
    if !wait {
        let state = status
            .state()
            .map_or("unknown".to_owned(), |s| format!("{s:?}").to_lowercase());
        return Ok(ArmReport {
            json: json!({ "request_id": request_id, "state": state, "detail": status.detail.as_str() }),
            ok: status.state() != Ok(MotionState::Failed),
        });
    }
    let after = latest_state(&mut states, ipc, status.stamp_ns)?;
    let done = status.state() == Ok(MotionState::Done);
    let reason = status
        .reason()
        .map_or("unknown".to_owned(), |r| format!("{r:?}").to_lowercase());
    let mut report = json!({
        "request_id": request_id,
        "state": if done { "done" } else { "failed" },
        "reason": reason,
        "detail": status.detail.as_str(),
        "controller": mode_name(&after, stall_ns),
    });
    if matches!(kind, MotionKind::Recover | MotionKind::Resume) {
        report["state"] = Value::from(mode_name(&after, stall_ns));
        report["fault"] = fault_value(&after);
        report["stopped"] = Value::from(after.stopped == 1);
    } else {
        let chain = PANDA.chain()?;
        let goal = match target {
            Some([x, y, z]) => [x, y, z + POINT_HEIGHT_M],
            None => chain.forward(home_q).tcp.translation.vector.into(),
        };
        let e: f64 = (0..3)
            .map(|i| (after.tcp_in_base_m[i] - goal[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        report["tcp_error_mm"] = Value::from(e * 1e3);
    }
    Ok(ArmReport {
        json: report,
        ok: done,
    })
}

/// Sends a stop at once, then waits at most [`STOP_TIMEOUT`] for the controller to report the
/// arm at rest, and checks that it stays there.
fn stop(ipc: &Ipc, stall_ns: u64) -> Result<ArmReport, ArmCliError> {
    let stops = ipc.publisher::<StopRequest>()?;
    // Listening for the answer must not keep the stop from going out.
    let statuses = ipc.subscriber::<MotionStatus>();
    let request_id = fresh_id();
    let sent = monotonic_now_ns();
    let received = stops.send(StopRequest {
        request_id,
        stamp_ns: sent,
        ..Default::default()
    })?;
    if received == 0 {
        return Err(ArmCliError::StopNotReceived(request_id));
    }
    let mut statuses = statuses?;
    let states = &mut ipc.subscriber::<ControllerState>()?;
    let status = await_status(&mut statuses, ipc, request_id, false, STOP_TIMEOUT)?;
    let stop_ms = status.stamp_ns.saturating_sub(sent) as f64 * 1e-6;
    // At rest: over 100 ms no joint drifts faster than twice the velocity below which the
    // controller declared rest (an impedance-held arm settles exponentially).
    let a = latest_state(states, ipc, status.stamp_ns)?;
    std::thread::sleep(Duration::from_millis(100));
    let b = latest_state(states, ipc, a.stamp_ns + 1)?;
    let dt_s = b.stamp_ns.saturating_sub(a.stamp_ns) as f64 * 1e-9;
    let bound = 2.0 * REST_VELOCITY_RAD_PER_S * dt_s.max(1e-3);
    let drift = (0..DOF)
        .map(|i| (a.q_rad[i] - b.q_rad[i]).abs())
        .fold(0.0, f64::max);
    let still = drift <= bound;
    let done = status.state() == Ok(MotionState::Done);
    Ok(ArmReport {
        json: json!({
            "request_id": request_id,
            "state": mode_name(&b, stall_ns),
            "at_rest": done && still,
            "stop_ms": stop_ms,
            "drift_rad_per_s": drift / dt_s.max(1e-3),
            "detail": status.detail.as_str(),
        }),
        ok: done,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_controller_whose_control_thread_reported_long_ago_is_shown_unresponsive() {
        let mut s = ControllerState {
            mode: ControllerMode::Holding as u8,
            control_stamp_ns: monotonic_now_ns(),
            ..Default::default()
        };
        let stall_ns = 100_000_000;
        assert_eq!(mode_name(&s, stall_ns), "holding");
        s.control_stamp_ns = monotonic_now_ns() - 2 * stall_ns;
        assert_eq!(mode_name(&s, stall_ns), "unresponsive");
        let json = status_json(&s, stall_ns);
        assert!(json["control_age_ms"].as_f64().unwrap() >= 200.0, "{json}");
    }
}
