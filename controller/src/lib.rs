//! # controller
//!
//! The 1 kHz joint-impedance loop. The arm is the clock: every [`ArmState`](shm_types::ArmState)
//! is answered by one [`TorqueCommand`](shm_types::TorqueCommand) computed by
//! [`JointImpedance`], a stage that does no I/O and allocates nothing, so the same code runs in
//! the process, the tests and the benchmarks. [`ControlLoop`] adds the bookkeeping around it
//! (hold target, motion requests).
//!
//! Motion requests (point at, grasp, go home) are planned on a thread of their own
//! ([`planning`]) with the robot model ([`robot_model`]) and the motion generators ([`motion`]); the
//! loop only samples finished plans.

pub mod collision;
pub mod fci;
mod joint_impedance;
pub mod motion;
pub mod planning;
pub mod realtime_audit;
pub mod robot_call;
pub mod runtime;
pub mod state_machine;

pub use joint_impedance::{JointImpedance, NonFiniteTorque};
pub use state_machine::{Command, ControlStateMachine, Event, Motion};
