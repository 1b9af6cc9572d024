//! # controller
//!
//! The 1 kHz joint-impedance loop. The arm is the clock: every [`ArmState`](shm_types::ArmState)
//! is answered by one [`TorqueCommand`](shm_types::TorqueCommand) computed by
//! [`JointImpedance`], a stage that does no I/O and allocates nothing, so the same code runs in
//! the process, the tests and the benchmarks. [`ControlLoop`] adds the bookkeeping around it
//! (hold target, motion requests).
//!
//! Trajectories (pointing, grasping) and the Panda model (Coriolis) arrive with issue 4; until
//! then the loop holds the configuration it started in and refuses motions it cannot execute.

mod control_loop;
mod joint_impedance;
pub mod model;
pub mod motion;
pub mod realtime;

pub use control_loop::{ControlLoop, MotionOutcome};
pub use joint_impedance::JointImpedance;
