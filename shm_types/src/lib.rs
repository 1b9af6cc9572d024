//! # shm_types: the contract between igrasp processes
//!
//! Every type that crosses a process boundary: `#[repr(C)]`, [`ZeroCopySend`](iceoryx2::prelude::ZeroCopySend),
//! fixed size, no pointers, a versioned type name, and a compile-time size and alignment check.
//! Layouts have no implicit padding (explicit `reserved` fields instead), so two processes that
//! agree on the type name agree on every byte.
//!
//! A sample read from shared memory is untrusted. Consumers pass it through a [`Gate`], which runs
//! the type's [`Validate`] check (counts, indices, NaN and infinities, UTF-8, enum codes) and counts
//! and logs rejections. Enums travel as `u8` codes ([`WireCode`]).
//!
//! Units are SI (m, rad, Nm, s); stamps are CLOCK_MONOTONIC nanoseconds on the robot PC. Frames
//! are named in field names: `_in_base` is the robot base frame, `_px` the colour image.
//!
//! [`Topic`] names the service each payload travels on; the `node` crate opens them.

pub mod arm;
pub mod camera;
pub mod controller;
pub mod dialogue;
pub mod dialogue_event;
pub mod grounding;
pub mod latency;
pub mod motion;
pub mod pose;
pub mod services;
pub mod text;
pub mod truth;
pub mod validate;
pub mod vocabulary;
pub mod wire_code;

pub use arm::{
    ARM_ENVELOPE, ArmState, GRASP_UNHEARD, GripperAction, GripperCommand, JointEnvelope, N_JOINTS,
    TorqueCommand, error_flags,
};
pub use camera::{CameraFrameHeader, FrameView, Intrinsics, PinholeCamera, frame_payload_len};
pub use controller::{ArmRecovery, ControllerMode, ControllerState, FaultCode, StopRequest};
pub use dialogue::{AnswerKind, DialogueAnswer, DialogueQuestion, NO_OBJECT, Query, QuestionKind};
pub use dialogue_event::{DialogueEvent, DialogueEventKind};
pub use grounding::{GraspStatus, GroundingResult, MAX_OBJECTS, ObjectGrounding, axis_angle_rad};
pub use latency::{LatencyTrail, Stage, monotonic_now_ns};
pub use motion::{FailureReason, MotionKind, MotionRequest, MotionState, MotionStatus};
pub use pose::{EXTRINSICS_TOLERANCE_M, EXTRINSICS_TOLERANCE_RAD, Pose};
pub use services::{Message, Topic};
pub use text::{TEXT_CAPACITY, Text};
pub use truth::{NO_COLOR, ObjectPoses, PlacedObject, SceneTruth, TrueObject};
pub use validate::{Gate, Rejection, Validate};
pub use vocabulary::{Attribute, COLORS, LOCATIONS, N_COLORS, N_LOCATIONS};
pub use wire_code::WireCode;

/// Fails to compile when a wire type's size or alignment changes: bump its `.vN` type name too.
macro_rules! assert_layout {
    ($($ty:ty: $size:expr, $align:expr;)+) => {
        $(const _: () = assert!(core::mem::size_of::<$ty>() == $size && core::mem::align_of::<$ty>() == $align);)+
    };
}

assert_layout! {
    Text: 256, 2;
    Pose: 56, 8;
    LatencyTrail: 64, 8;
    CameraFrameHeader: 184, 8;
    ObjectGrounding: 344, 8;
    GroundingResult: 11_160, 8;
    Query: 336, 8;
    DialogueEvent: 1312, 8;
    DialogueQuestion: 360, 8;
    DialogueAnswer: 344, 8;
    MotionRequest: 168, 8;
    MotionStatus: 352, 8;
    ArmState: 272, 8;
    TorqueCommand: 72, 8;
    TrueObject: 320, 8;
    SceneTruth: 10_504, 8;
    GripperCommand: 56, 8;
    ControllerState: 472, 8;
    StopRequest: 80, 8;
    ArmRecovery: 16, 8;
}
