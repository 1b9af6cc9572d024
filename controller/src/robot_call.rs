//! The blocking calls the controller makes to the robot and the hand, each with the deadline
//! past which the robot counts as not answering it.

/// A blocking call to the robot or the hand, and its deadline.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum RobotCall {
    /// Connecting to the robot: TCP connect (franka-rs gives it 1 s) and the protocol's
    /// handshake.
    Connect = 1,
    /// Reading one state outside a motion (franka-rs's UDP read gives up after 1 s by itself).
    ReadOnce = 2,
    /// `set_collision_behavior`.
    SetCollisionBehavior = 3,
    /// `set_joint_impedance`.
    SetJointImpedance = 4,
    /// `set_load`.
    SetLoad = 5,
    /// `automatic_error_recovery`.
    AutomaticErrorRecovery = 6,
    /// Starting torque control: the Move command's first reply, until the first state comes to
    /// the callback.
    Move = 7,
    /// Ending torque control: the Move command's final reply after the motion finished.
    FinishMotion = 8,
    /// Connecting to the hand.
    GripperConnect = 9,
    /// The hand's homing (both fingers' full stroke).
    Homing = 10,
    /// The hand moving its fingers.
    GripperMove = 11,
    /// The hand grasping.
    Grasp = 12,
    /// The hand stopping.
    GripperStop = 13,
    /// Waiting for the next state in a motion, between two torque callbacks (franka-rs's UDP
    /// read gives up after 1 s by itself).
    NextState = 14,
}

impl RobotCall {
    /// Every call.
    pub const ALL: [RobotCall; 14] = [
        RobotCall::Connect,
        RobotCall::ReadOnce,
        RobotCall::SetCollisionBehavior,
        RobotCall::SetJointImpedance,
        RobotCall::SetLoad,
        RobotCall::AutomaticErrorRecovery,
        RobotCall::Move,
        RobotCall::FinishMotion,
        RobotCall::GripperConnect,
        RobotCall::Homing,
        RobotCall::GripperMove,
        RobotCall::Grasp,
        RobotCall::GripperStop,
        RobotCall::NextState,
    ];

    /// The call's name, as faults and logs give it ("set_load").
    pub fn name(self) -> &'static str {
        match self {
            RobotCall::Connect => "connect",
            RobotCall::ReadOnce => "read_once",
            RobotCall::SetCollisionBehavior => "set_collision_behavior",
            RobotCall::SetJointImpedance => "set_joint_impedance",
            RobotCall::SetLoad => "set_load",
            RobotCall::AutomaticErrorRecovery => "automatic_error_recovery",
            RobotCall::Move => "move",
            RobotCall::FinishMotion => "finish_motion",
            RobotCall::GripperConnect => "gripper_connect",
            RobotCall::Homing => "homing",
            RobotCall::GripperMove => "gripper_move",
            RobotCall::Grasp => "grasp",
            RobotCall::GripperStop => "gripper_stop",
            RobotCall::NextState => "next_state",
        }
    }

    /// How long the call may take before the robot counts as not answering, ns: a few times
    /// what it takes on a Panda or a Franka Hand (the hand's commands answer when the fingers
    /// stop: homing runs both full strokes, a grasp or move one at most).
    pub fn deadline_ns(self) -> u64 {
        const MS: u64 = 1_000_000;
        match self {
            RobotCall::Connect | RobotCall::GripperConnect => 3_000 * MS,
            RobotCall::ReadOnce | RobotCall::NextState => 1_500 * MS,
            RobotCall::AutomaticErrorRecovery => 3_000 * MS,
            RobotCall::SetCollisionBehavior
            | RobotCall::SetJointImpedance
            | RobotCall::SetLoad
            | RobotCall::Move
            | RobotCall::FinishMotion
            | RobotCall::GripperStop => 1_000 * MS,
            RobotCall::Homing => 10_000 * MS,
            RobotCall::GripperMove | RobotCall::Grasp => 5_000 * MS,
        }
    }

    /// Whether the call goes to the hand (its own connection) rather than the arm.
    pub fn to_hand(self) -> bool {
        matches!(
            self,
            RobotCall::GripperConnect
                | RobotCall::Homing
                | RobotCall::GripperMove
                | RobotCall::Grasp
                | RobotCall::GripperStop
        )
    }

    pub(crate) fn from_code(code: u8) -> Option<Self> {
        Self::ALL.iter().copied().find(|c| *c as u8 == code)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn every_call_has_a_name_of_its_own_and_a_deadline() {
        let mut names: Vec<_> = RobotCall::ALL.iter().map(|c| c.name()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), RobotCall::ALL.len());
        for c in RobotCall::ALL {
            assert_eq!(RobotCall::from_code(c as u8), Some(c));
            assert!(c.deadline_ns() >= 1_000 * MS, "{c:?}");
            assert_eq!(
                c.to_hand(),
                c.name().starts_with("gripper")
                    || matches!(c, RobotCall::Homing | RobotCall::Grasp),
                "{c:?}"
            );
        }
        assert_eq!(RobotCall::from_code(0), None);
    }
}
