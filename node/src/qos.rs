//! Which entry of the configuration's QoS table belongs to which topic.

use igrasp_config::{QosTable, ServiceQos};
use shm_types::Topic;

/// The QoS `table` sets for `topic`.
pub fn qos_of(topic: Topic, table: &QosTable) -> &ServiceQos {
    match topic {
        Topic::CameraFrames => &table.camera_frames,
        Topic::Grounding => &table.grounding,
        Topic::Query => &table.query,
        Topic::Question => &table.question,
        Topic::Answer => &table.answer,
        Topic::MotionRequest => &table.motion_request,
        Topic::MotionStatus => &table.motion_status,
        Topic::ArmState => &table.arm_state,
        Topic::TorqueCommand => &table.torque_command,
        Topic::GripperCommand => &table.gripper_command,
        Topic::MotionStop => &table.motion_stop,
        Topic::ControllerState => &table.controller_state,
        Topic::ArmRecovery => &table.arm_recovery,
        Topic::SceneTruth => &table.scene_truth,
        Topic::ObjectPoses => &table.object_poses,
        Topic::DialogueEvent => &table.dialogue_event,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_topic_has_its_own_qos_entry_in_the_tables_order() {
        let config = igrasp_config::Config::defaults().unwrap();
        let qos: Vec<_> = Topic::ALL
            .iter()
            .map(|t| qos_of(*t, &config.ipc.qos) as *const _)
            .collect();
        let entries: Vec<_> = config
            .ipc
            .qos
            .entries()
            .iter()
            .map(|(_, q)| *q as *const _)
            .collect();
        assert_eq!(
            qos, entries,
            "Topic::ALL and QosTable::entries must list the same services in one order"
        );
    }
}
