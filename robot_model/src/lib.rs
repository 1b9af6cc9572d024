//! # robot_model: what the robot is
//!
//! A robot is one [`RobotSpec`]: hardware limits, the rules of its 1 kHz interface, its hand,
//! its URDF and its ready pose; the Panda ([`PANDA`]) is the first. From the URDF come the
//! 7-DOF chain ([`ArmChain`]), its kinematics ([`Frames`], the Jacobian), inverse kinematics
//! ([`IkConfig`]) and dynamics ([`ArmDynamics`]: RNEA, gravity, Coriolis, mass matrix, payload,
//! friction); [`errors`] names the robot's own errors. Everything per call is allocation-free.
//!
//! The controller (what the robot does) and the fake robots of `sim` (a robot that is not
//! there) both depend on this crate and on nothing of each other.

mod chain;
mod dynamics;
pub mod errors;
mod ik;
mod kinematics;
mod panda;
mod spec;

pub use chain::{ArmChain, BodyInertia, DOF, JointModel, ModelError, pose as urdf_pose};
pub use dynamics::{ArmDynamics, GRAVITY, Payload, friction};
pub use ik::{IkConfig, IkSolution, Unreachable};
pub use kinematics::{Frames, Matrix6x7};
pub use panda::PANDA;
pub use spec::{ArmLimits, ControlInterface, HandSpec, RobotSpec};

// The wire carries one value a joint.
const _: () = assert!(DOF == shm_types::N_JOINTS);
