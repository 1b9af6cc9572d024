//! The controller's state as published for the planner and operators, from the control thread's
//! snapshot.

use crate::state_machine::{Event, FaultRecord, Snapshot};
use robot_model::ArmChain;
use shm_types::{ControllerMode, ControllerState, FaultCode, Text, monotonic_now_ns};

/// The wire form of `snapshot`, with the TCP from `chain`'s forward kinematics; a fault the io
/// side latched (`io_fault`) that the snapshot does not show yet is shown (its control thread
/// may not be heard at all).
pub fn controller_state(
    snapshot: &Snapshot,
    chain: &ArmChain,
    io_fault: Option<FaultRecord>,
) -> ControllerState {
    let tcp = chain.forward(&snapshot.q).tcp.translation.vector;
    let fault = snapshot.fault.or(io_fault);
    let mode = match (snapshot.fault, fault) {
        (None, Some(_)) => ControllerMode::Fault,
        _ => snapshot.mode,
    };
    ControllerState {
        stamp_ns: monotonic_now_ns(),
        control_stamp_ns: snapshot.taken_ns,
        arm_seq: snapshot.arm_seq,
        request_id: snapshot.request_id,
        q_rad: snapshot.q,
        q_desired_rad: snapshot.q_desired,
        tcp_in_base_m: [tcp.x, tcp.y, tcp.z],
        gripper_width_m: snapshot.gripper_width_m.clamp(0.0, 0.1),
        fault_value: fault.map_or(0.0, |f| if f.value.is_finite() { f.value } else { 0.0 }),
        lost_states: snapshot.lost_states,
        rejected_states: snapshot.rejected_states,
        arm_error_flags: snapshot.arm_flags,
        mode: mode as u8,
        fault: fault.map_or(FaultCode::None, |f| f.code) as u8,
        fault_joint: fault.map_or(0, |f| f.joint),
        grasped: u8::from(snapshot.grasped),
        stopped: u8::from(snapshot.stopped),
        detail: Text::new(&fault.map_or_else(String::new, |f| f.to_string())),
        ..Default::default()
    }
}

/// Logs what the control thread did (on the non-real-time thread).
pub fn log_event(event: &Event) {
    match event {
        Event::Faulted { fault, aborted, .. } => {
            tracing::error!(aborted = ?aborted, code = fault.code.name(), "fault: {fault}")
        }
        Event::ModeChanged { mode } => tracing::info!(mode = mode.name(), "mode"),
        Event::Stopped { stop_s, .. } => tracing::info!(stop_ms = stop_s * 1e3, "at rest"),
        Event::Refused { request_id, why } => {
            tracing::warn!(request = request_id, why = ?why, "refused")
        }
        Event::GraspMissed {
            request_id,
            width_m,
            expected_m,
        } => tracing::warn!(request = request_id, width_m, expected_m, "grasp missed"),
        Event::Recovered { request_id, .. } => tracing::info!(request = request_id, "recovered"),
        Event::Resumed { request_id, .. } => tracing::info!(request = request_id, "resumed"),
        Event::LoadIdentified {
            request_id,
            mass_kg,
            residual_nm,
            fastest_rad_per_s,
            held,
        } => tracing::info!(
            request = request_id,
            mass_kg,
            residual_nm,
            fastest_rad_per_s,
            held,
            "load in the hand identified"
        ),
        Event::LoadReleased {
            request_id,
            mass_kg,
        } => tracing::info!(request = request_id, mass_kg, "load released"),
        other => tracing::debug!(event = ?other, "control"),
    }
}
