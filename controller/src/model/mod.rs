//! The Panda model: a 7-DOF chain from URDF ([`ArmChain`]), its kinematics ([`Frames`],
//! Jacobian), inverse kinematics ([`IkConfig`]) and dynamics ([`ArmDynamics`]: RNEA, gravity, Coriolis, mass matrix, payload,
//! friction). Everything per call is allocation-free.

mod chain;
mod dynamics;
mod ik;
mod kinematics;

pub(crate) use chain::pose as urdf_pose;
pub use chain::{ArmChain, BodyInertia, DOF, JointModel, ModelError};
pub use dynamics::{ArmDynamics, GRAVITY, Payload, friction};
pub use ik::{IkConfig, IkSolution, Unreachable};
pub use kinematics::{Frames, Matrix6x7};

/// The project's Panda URDF, `config/panda.urdf`.
pub const PANDA_URDF: &str = include_str!("../../../config/panda.urdf");

/// The Panda's ready pose [0, -pi/4, 0, -3 pi/4, 0, pi/2, pi/4], rad (REFERENCE.md section 2).
pub const READY_Q: [f64; DOF] = [
    0.0,
    -core::f64::consts::FRAC_PI_4,
    0.0,
    -3.0 * core::f64::consts::FRAC_PI_4,
    0.0,
    core::f64::consts::FRAC_PI_2,
    core::f64::consts::FRAC_PI_4,
];

/// The default TCP link.
pub const DEFAULT_TCP_LINK: &str = "panda_hand_tcp";

/// The project's Panda.
pub fn panda() -> Result<ArmChain, ModelError> {
    ArmChain::from_urdf_str(PANDA_URDF, DEFAULT_TCP_LINK)
}
