//! One deterministic sample of every wire type, with every field set to a distinct, valid value,
//! so that a field swapped, truncated or dropped in transit is caught.

use shm_types::*;

fn unit_quaternion(seed: f64) -> [f64; 4] {
    let q = [seed, 1.0 + seed, 2.0 - seed, 0.5];
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    q.map(|v| v / n)
}

fn pose(seed: f64) -> Pose {
    Pose {
        translation_m: [0.1 * seed, -0.2 * seed, 0.3 + seed],
        rotation_xyzw: unit_quaternion(seed),
    }
}

fn trail(seed: u64) -> LatencyTrail {
    LatencyTrail {
        stamps_ns: core::array::from_fn(|i| 1_000_000 * seed + 1000 * i as u64 + 7),
    }
}

/// Non-ASCII text that fills most of the capacity.
pub fn text(seed: u32) -> Text {
    Text::new(&format!(
        "give me the green äpple 🍏 #{seed} {}",
        "·".repeat(90)
    ))
}

/// A camera frame header for a 64 x 48 frame.
pub fn camera_header() -> CameraFrameHeader {
    CameraFrameHeader {
        seq: 41,
        capture_time_ns: 1_234_567_890_123,
        width: 64,
        height: 48,
        intrinsics: Intrinsics {
            fx: 615.25,
            fy: 614.75,
            cx: 31.5,
            cy: 23.25,
        },
        depth_scale_m: 0.001,
        camera_in_base: pose(0.7),
        trail: trail(3),
    }
}

/// The payload of [`camera_header`]'s frame.
pub fn camera_payload() -> Vec<u8> {
    (0..camera_header().payload_len())
        .map(|i| (i * 31 % 251) as u8)
        .collect()
}

/// A full grounding result (MAX_OBJECTS objects).
pub fn grounding() -> GroundingResult {
    let mut g = GroundingResult {
        frame_seq: 41,
        query_id: 9,
        image_size_px: [640, 480],
        trail: trail(4),
        ..Default::default()
    };
    for i in 0..MAX_OBJECTS {
        let f = i as f64;
        g.push(ObjectGrounding {
            id: 100 + i as u64,
            bbox_px: [f, 2.0 * f, 10.0 + f, 20.0 + 2.0 * f],
            centre_px: [5.0 + f, 11.0 + 2.0 * f],
            centroid_in_base_m: [0.4 + 0.01 * f, -0.3 + 0.02 * f, 0.035 + 0.001 * f],
            extent_m: [0.07, 0.06 + 0.001 * f, 0.09],
            yaw_rad: -1.5 + 0.09 * f,
            grasp_in_base: pose(0.1 + 0.01 * f),
            grasp_width_m: 0.05 + 0.0005 * f,
            grasp_status: (i % 3) as u32,
            reserved: 0,
            target_score: -1.5 + 0.1 * f,
            color_prob: core::array::from_fn(|k| ((i * 10 + k) % 97) as f64 / 100.0),
            location_prob: core::array::from_fn(|k| ((i * 9 + k) % 89) as f64 / 100.0),
        });
    }
    g
}

/// A dialogue event over every object.
pub fn dialogue_event() -> DialogueEvent {
    let mut e = DialogueEvent {
        query_id: 9,
        time_ns: 123_456_789,
        kind: DialogueEventKind::Heard as u8,
        questions: 3,
        object: 5,
        n_objects: MAX_OBJECTS as u32,
        text: text(7),
        ..Default::default()
    };
    for i in 0..MAX_OBJECTS {
        e.belief[i] = (i + 1) as f64 / 528.0;
        e.centroid_in_base_m[i] = [0.3 + 0.01 * i as f64, -0.2, 0.04];
    }
    e
}

/// A query.
pub fn query() -> Query {
    Query {
        query_id: 9,
        revision: 2,
        reserved: 0,
        trail: trail(1),
        text: text(1),
    }
}

/// An attribute question offering three colours.
pub fn question() -> DialogueQuestion {
    let mut q = DialogueQuestion {
        query_id: 9,
        question_id: 2,
        trail: trail(5),
        pointed_object: NO_OBJECT,
        kind: QuestionKind::AskAttribute as u8,
        attribute: Attribute::Color as u8,
        n_offered: 3,
        text: text(2),
        ..Default::default()
    };
    q.offered_values[..3].copy_from_slice(&[2, 4, 9]);
    q
}

/// An attribute answer.
pub fn answer() -> DialogueAnswer {
    DialogueAnswer {
        query_id: 9,
        question_id: 2,
        trail: trail(6),
        kind: AnswerKind::AttributeValue as u8,
        attribute: Attribute::Color as u8,
        value: 4,
        text: text(3),
        ..Default::default()
    }
}

/// A grasp request.
pub fn motion_request() -> MotionRequest {
    MotionRequest {
        request_id: 77,
        object_id: 103,
        target_in_base: pose(0.3),
        gripper_width_m: 0.055,
        grasp_force_n: 60.5,
        speed_fraction: 0.25,
        trail: trail(7),
        kind: MotionKind::Grasp as u8,
        ..Default::default()
    }
}

/// A request of `kind` at `at` (base frame, m) as an operator sends it in the process tests: a
/// grasp points the TCP straight down (a half turn about x) on an object 0.05 m wide, with
/// 40 N, at half speed.
pub fn motion_at(request_id: u64, kind: MotionKind, at: [f64; 3]) -> MotionRequest {
    MotionRequest {
        request_id,
        target_in_base: Pose {
            translation_m: at,
            rotation_xyzw: [1.0, 0.0, 0.0, 0.0],
        },
        gripper_width_m: 0.05,
        grasp_force_n: 40.0,
        speed_fraction: 0.5,
        kind: kind as u8,
        ..Default::default()
    }
}

/// A failed motion status.
pub fn motion_status() -> MotionStatus {
    MotionStatus {
        request_id: 77,
        stamp_ns: 987_654_321,
        progress: 0.625,
        trail: trail(8),
        state: MotionState::Failed as u8,
        reason: FailureReason::Unreachable as u8,
        detail: text(4),
        ..Default::default()
    }
}

/// An arm state.
pub fn arm_state() -> ArmState {
    ArmState {
        seq: 123_456,
        robot_time_ns: 123_456_000_000,
        published_ns: 5_555_555,
        q: core::array::from_fn(|i| -0.5 + 0.1 * i as f64),
        dq: core::array::from_fn(|i| 0.01 * (i as f64 + 1.0)),
        tau_measured: core::array::from_fn(|i| -3.0 + i as f64),
        tau_commanded: core::array::from_fn(|i| 0.25 * i as f64),
        gripper_width_m: 0.0425,
        control_command_success_rate: 0.97,
        error_flags: error_flags::JOINT_VELOCITY_LIMIT | error_flags::COLLISION,
        grasped: 1,
        reserved: [0; 3],
    }
}

/// A torque command.
pub fn torque_command() -> TorqueCommand {
    TorqueCommand {
        state_seq: 123_456,
        published_ns: 6_666_666,
        tau: core::array::from_fn(|i| 1.5 - 0.5 * i as f64),
    }
}

/// A grasp command to the gripper.
pub fn gripper_command() -> GripperCommand {
    GripperCommand {
        command_id: 5,
        width_m: 0.051,
        speed_m_per_s: 0.1,
        force_n: 60.0,
        epsilon_inner_m: 0.005,
        epsilon_outer_m: 0.006,
        action: GripperAction::Grasp as u8,
        ..Default::default()
    }
}

/// A stop request.
pub fn stop_request() -> StopRequest {
    StopRequest {
        request_id: 77,
        stamp_ns: 7_777_777,
        trail: trail(7),
    }
}

/// A controller state in a fault.
pub fn controller_state() -> ControllerState {
    ControllerState {
        stamp_ns: 8_888_888,
        arm_seq: 123_457,
        request_id: 3,
        q_rad: core::array::from_fn(|i| -0.4 + 0.1 * i as f64),
        q_desired_rad: core::array::from_fn(|i| -0.41 + 0.1 * i as f64),
        tcp_in_base_m: [0.45, -0.05, 0.31],
        gripper_width_m: 0.031,
        fault_value: 0.125,
        lost_states: 12,
        rejected_states: 2,
        arm_error_flags: error_flags::COLLISION,
        mode: ControllerMode::Fault as u8,
        fault: FaultCode::FollowingError as u8,
        fault_joint: 4,
        grasped: 1,
        detail: text(5),
        ..Default::default()
    }
}

/// An arm recovery request.
pub fn arm_recovery() -> ArmRecovery {
    ArmRecovery {
        command_id: 9,
        stamp_ns: 9_999_999,
    }
}

/// A scene truth with every object slot filled.
pub fn scene_truth() -> SceneTruth {
    let mut t = SceneTruth {
        target: 5,
        n_objects: MAX_OBJECTS as u32,
        query: text(6),
        ..Default::default()
    };
    for (i, o) in t.objects.iter_mut().enumerate() {
        let f = i as f64;
        *o = TrueObject {
            position_in_base_m: [0.4 + 0.01 * f, -0.3 + 0.02 * f, 0.001 * f],
            yaw_rad: -1.0 + 0.07 * f,
            size_m: [0.05 + 0.001 * f, 0.06, 0.07],
            id: i as u32 + 1,
            colors: [
                (i % 10) as u8,
                if i % 3 == 0 {
                    NO_COLOR
                } else {
                    ((i + 4) % 10) as u8
                },
            ],
            reserved: [0; 2],
            category: text(i as u32),
        };
    }
    t
}

/// Object poses with every slot filled.
pub fn object_poses() -> ObjectPoses {
    let mut p = ObjectPoses {
        arm_seq: 123_456,
        n_objects: MAX_OBJECTS as u32,
        ..Default::default()
    };
    for (i, o) in p.objects.iter_mut().enumerate() {
        let f = i as f64;
        let half = 0.05 * f;
        *o = PlacedObject {
            id: i as u32 + 1,
            reserved: 0,
            position_in_base_m: [0.4 + 0.01 * f, -0.3 + 0.02 * f, 0.002 * f],
            orientation_xyzw: [0.0, 0.0, half.sin(), half.cos()],
        };
    }
    p
}

/// The bytes of a padding-free wire value (every wire type is; `shm_types` asserts the sizes).
pub fn bytes_of<T: Copy>(value: &T) -> &[u8] {
    // SAFETY: wire types are repr(C) without implicit padding, so every byte is initialised.
    unsafe {
        core::slice::from_raw_parts((value as *const T).cast::<u8>(), core::mem::size_of::<T>())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_fixture_is_valid() {
        assert!(
            camera_header()
                .check_with_payload(&camera_payload())
                .is_ok()
        );
        assert_eq!(grounding().validate(), Ok(()));
        assert_eq!(query().validate(), Ok(()));
        assert_eq!(question().validate(), Ok(()));
        assert_eq!(answer().validate(), Ok(()));
        assert_eq!(motion_request().validate(), Ok(()));
        assert_eq!(motion_status().validate(), Ok(()));
        assert_eq!(arm_state().validate(), Ok(()));
        assert_eq!(torque_command().validate(), Ok(()));
        assert_eq!(gripper_command().validate(), Ok(()));
        assert_eq!(stop_request().validate(), Ok(()));
        assert_eq!(controller_state().validate(), Ok(()));
        assert_eq!(arm_recovery().validate(), Ok(()));
        assert_eq!(scene_truth().validate(), Ok(()));
    }
}
