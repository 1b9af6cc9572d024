//! Where the non-real-time side sends what is not a torque: gripper commands and recovery
//! requests go to the fake arm's services (shm backend) or to the threads that own the robot's
//! and the hand's connections (fci backend).

use crate::fci::{FciGripper, HandShared};
use igrasp_config::{Config, ControllerBackend};
use shm_types::ipc::{Ipc, IpcError, Publisher};
use shm_types::{ArmRecovery, GripperCommand};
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
    },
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
                ArmSide::Fci {
                    gripper: FciGripper::spawn(
                        fci.gripper_address.clone(),
                        Arc::clone(hand),
                        Duration::from_millis(u64::from(fci.reconnect_period_ms)),
                    ),
                }
            }
        })
    }

    /// Hands `command` to the gripper.
    pub fn gripper(&self, command: GripperCommand) -> Result<(), String> {
        match self {
            ArmSide::Shm { gripper, .. } => {
                gripper.send(command).map(drop).map_err(|e| e.to_string())
            }
            ArmSide::Fci { gripper, .. } => gripper
                .send(command)
                .then_some(())
                .ok_or_else(|| "the gripper's queue is full".to_owned()),
        }
    }

    /// Asks the arm to recover from its reflex.
    pub fn recover(&self, request: ArmRecovery) -> Result<(), String> {
        match self {
            ArmSide::Shm { recovery, .. } => {
                recovery.send(request).map(drop).map_err(|e| e.to_string())
            }
            ArmSide::Fci { .. } => Ok(()),
        }
    }
}
