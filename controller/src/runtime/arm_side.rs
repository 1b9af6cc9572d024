//! Where the non-real-time side sends what is not a torque: gripper commands and recovery
//! requests go to the fake arm's services (shm backend) or to the threads that own the robot's
//! and the hand's connections (fci backend).

use super::liveness::{CallSlot, Line};
use crate::fci::connection_cut::{GRIPPER_PORT, ROBOT_PORT, cut_connections_to, peers_of};
use crate::fci::{FciGripper, HandShared};
use igrasp_config::{Config, ControllerBackend};
use node::ipc::{Ipc, IpcError, Publisher};
use shm_types::{ArmRecovery, GripperCommand};
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

/// The arm's non-torque inputs.
pub enum ArmSide {
    /// The fake arm process's services.
    Shm {
        /// Gripper commands.
        gripper: Publisher<GripperCommand>,
        /// Recovery requests.
        recovery: Publisher<ArmRecovery>,
    },
    /// A robot over FCI (whose recovery the control thread, which owns the connection, runs
    /// itself at the moment the state machine asks for it).
    Fci {
        /// The hand's client.
        gripper: FciGripper,
        /// The hand's state and its threads' calls.
        hand: Arc<HandShared>,
        /// Where the robot's command connection goes.
        robot_peers: Vec<SocketAddr>,
        /// Where the hand's command connection goes.
        gripper_peers: Vec<SocketAddr>,
    },
}

/// Why a command did not reach the arm's side.
#[derive(Debug, thiserror::Error)]
pub enum SendError {
    /// The service refused it.
    #[error(transparent)]
    Ipc(#[from] node::ipc::IpcError),
    /// The hand's thread has not taken the last commands yet.
    #[error("the gripper's queue is full")]
    GripperQueueFull,
}

impl ArmSide {
    /// The side for `config`'s backend; an fci hand reports its state into `hand`.
    pub fn open(config: &Config, ipc: &Ipc, hand: &Arc<HandShared>) -> Result<Self, IpcError> {
        Ok(match config.controller.backend {
            ControllerBackend::Shm => ArmSide::Shm {
                gripper: ipc.publisher()?,
                recovery: ipc.publisher()?,
            },
            ControllerBackend::Fci => {
                let fci = &config.controller.fci;
                let robot_peers = peers_of(&fci.robot_address, ROBOT_PORT);
                let gripper_peers = peers_of(&fci.gripper_address, GRIPPER_PORT);
                for (what, address, peers) in [
                    ("robot", &fci.robot_address, &robot_peers),
                    ("gripper", &fci.gripper_address, &gripper_peers),
                ] {
                    if peers.is_empty() {
                        tracing::warn!(%address, "the {what}'s address does not resolve: a call that hangs cannot be cut");
                    }
                }
                ArmSide::Fci {
                    gripper: FciGripper::spawn(
                        fci.gripper_address.clone(),
                        Arc::clone(hand),
                        Duration::from_millis(u64::from(fci.reconnect_period_ms)),
                    ),
                    hand: Arc::clone(hand),
                    robot_peers,
                    gripper_peers,
                }
            }
        })
    }

    /// Hands `command` to the gripper.
    pub fn gripper(&self, command: GripperCommand) -> Result<(), SendError> {
        match self {
            ArmSide::Shm { gripper, .. } => Ok(gripper.send(command).map(drop)?),
            ArmSide::Fci { gripper, .. } => gripper
                .send(command)
                .then_some(())
                .ok_or(SendError::GripperQueueFull),
        }
    }

    /// The hand's threads' blocking calls (none over shared memory).
    pub fn hand_calls(&self) -> Vec<&CallSlot> {
        match self {
            ArmSide::Shm { .. } => Vec::new(),
            ArmSide::Fci { hand, .. } => vec![&hand.command_call, &hand.stop_call],
        }
    }

    /// Whether the hand reports its state (always, over shared memory: the fake arm's hand).
    pub fn hand_heard(&self) -> bool {
        match self {
            ArmSide::Shm { .. } => true,
            ArmSide::Fci { hand, .. } => hand.reading().heard,
        }
    }

    /// Drops `line`'s connection (over FCI): a call blocked on it fails at once. Returns the
    /// connections cut (none over shared memory).
    pub fn cut(&self, line: Line) -> usize {
        match (self, line) {
            (ArmSide::Shm { .. }, _) => 0,
            (ArmSide::Fci { robot_peers, .. }, Line::Arm) => cut_connections_to(robot_peers),
            (ArmSide::Fci { gripper_peers, .. }, Line::Hand) => cut_connections_to(gripper_peers),
        }
    }

    /// Asks the arm to recover from its reflex.
    pub fn recover(&self, request: ArmRecovery) -> Result<(), SendError> {
        match self {
            ArmSide::Shm { recovery, .. } => Ok(recovery.send(request).map(drop)?),
            ArmSide::Fci { .. } => Ok(()),
        }
    }
}
