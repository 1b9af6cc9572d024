//! Service names: the one place that says which payload travels on which service.

use crate::{
    ArmRecovery, ArmState, CameraFrameHeader, ControllerState, DialogueAnswer, DialogueEvent,
    DialogueQuestion, GripperCommand, GroundingResult, MotionRequest, MotionStatus, ObjectPoses,
    Query, SceneTruth, StopRequest, TorqueCommand,
};

/// A publish-subscribe service of the system.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Topic {
    /// RGB-D frames, `[u8]` with a [`CameraFrameHeader`]: camera -> perception.
    CameraFrames,
    /// [`GroundingResult`]: perception -> planner.
    Grounding,
    /// [`Query`]: user -> perception, planner.
    Query,
    /// [`DialogueQuestion`]: planner -> user.
    Question,
    /// [`DialogueAnswer`]: user -> planner.
    Answer,
    /// [`MotionRequest`]: planner -> controller.
    MotionRequest,
    /// [`MotionStatus`]: controller -> planner.
    MotionStatus,
    /// [`ArmState`] at 1 kHz: arm -> controller.
    ArmState,
    /// [`TorqueCommand`] at 1 kHz: controller -> arm.
    TorqueCommand,
    /// [`GripperCommand`]: controller -> gripper.
    GripperCommand,
    /// [`StopRequest`]: planner, operator -> controller; never dropped.
    MotionStop,
    /// [`ControllerState`]: controller -> planner, operator.
    ControllerState,
    /// [`ArmRecovery`]: controller -> arm; never dropped.
    ArmRecovery,
    /// [`SceneTruth`]: simulated world -> simulated user, tests.
    SceneTruth,
    /// [`ObjectPoses`]: fake arm (whose world moves them) -> camera, tests.
    ObjectPoses,
    /// [`DialogueEvent`]: planner -> evaluation, profiling, pictures, logs.
    DialogueEvent,
}

impl Topic {
    /// Every topic.
    pub const ALL: [Topic; 16] = [
        Topic::CameraFrames,
        Topic::Grounding,
        Topic::Query,
        Topic::Question,
        Topic::Answer,
        Topic::MotionRequest,
        Topic::MotionStatus,
        Topic::ArmState,
        Topic::TorqueCommand,
        Topic::GripperCommand,
        Topic::MotionStop,
        Topic::ControllerState,
        Topic::ArmRecovery,
        Topic::SceneTruth,
        Topic::ObjectPoses,
        Topic::DialogueEvent,
    ];

    /// The iceoryx2 service name.
    pub const fn service_name(self) -> &'static str {
        match self {
            Topic::CameraFrames => "igrasp/camera/frames",
            Topic::Grounding => "igrasp/perception/grounding",
            Topic::Query => "igrasp/dialogue/query",
            Topic::Question => "igrasp/dialogue/question",
            Topic::Answer => "igrasp/dialogue/answer",
            Topic::MotionRequest => "igrasp/motion/request",
            Topic::MotionStatus => "igrasp/motion/status",
            Topic::ArmState => "igrasp/arm/state",
            Topic::TorqueCommand => "igrasp/arm/torque_command",
            Topic::GripperCommand => "igrasp/arm/gripper_command",
            Topic::MotionStop => "igrasp/motion/stop",
            Topic::ControllerState => "igrasp/controller/state",
            Topic::ArmRecovery => "igrasp/arm/recovery",
            Topic::SceneTruth => "igrasp/sim/truth",
            Topic::ObjectPoses => "igrasp/sim/poses",
            Topic::DialogueEvent => "igrasp/dialogue/event",
        }
    }

    /// Whether the service must never drop a sample: its subscribers' buffers do not overflow,
    /// and a publisher facing a full buffer waits (bounded) and then fails the send.
    pub const fn is_lossless(self) -> bool {
        matches!(self, Topic::MotionStop | Topic::ArmRecovery)
    }
}

/// A fixed-size payload and the topic it travels on.
pub trait Message:
    core::fmt::Debug + Copy + Default + iceoryx2::prelude::ZeroCopySend + crate::Validate + 'static
{
    /// The topic.
    const TOPIC: Topic;
}

macro_rules! message {
    ($($ty:ty => $topic:ident),+ $(,)?) => {
        $(impl Message for $ty { const TOPIC: Topic = Topic::$topic; })+
    };
}

message! {
    GroundingResult => Grounding,
    Query => Query,
    DialogueQuestion => Question,
    DialogueAnswer => Answer,
    MotionRequest => MotionRequest,
    MotionStatus => MotionStatus,
    ArmState => ArmState,
    TorqueCommand => TorqueCommand,
    GripperCommand => GripperCommand,
    StopRequest => MotionStop,
    ControllerState => ControllerState,
    ArmRecovery => ArmRecovery,
    SceneTruth => SceneTruth,
    ObjectPoses => ObjectPoses,
    DialogueEvent => DialogueEvent,
}

/// The header type of [`Topic::CameraFrames`] (its payload is `[u8]`).
pub type FrameHeader = CameraFrameHeader;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn service_names_are_unique() {
        let mut names: Vec<_> = Topic::ALL.iter().map(|t| t.service_name()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), Topic::ALL.len());
    }
}
