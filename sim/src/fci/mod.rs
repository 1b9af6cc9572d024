//! A Panda behind the real network protocol (`sim fci-robot`): the Franka Control Interface,
//! protocol version 5 as libfranka 0.9 speaks it, in front of the same [`FakeArm`] world as
//! the shared-memory fake arm (one world, two front ends). Any FCI v5 client can drive it; the
//! controller's `fci` backend is the one the tests use, so the code that runs in the lab is the
//! code the hardware-in-the-loop tests exercise.
//!
//! - [`robot_service`]: TCP command service (Connect, Move, StopMove, setters, recovery) and
//!   the 1 kHz UDP state stream;
//! - [`gripper_service`]: the Franka Hand's service, version 3;
//! - [`wire_state`]: the fake arm's state as the 2373-byte v5 `RobotState`;
//! - [`framing`]: both services' TCP framing; [`settings`]: what the client set;
//! - [`run`]: the process loop, loopback only.
//!
//! [`FakeArm`]: crate::FakeArm

pub mod framing;
pub mod gripper_service;
pub mod robot_service;
pub mod run;
pub mod settings;
pub mod wire_state;

pub use robot_service::{RobotHang, RobotService, ServiceCounters};
pub use run::{FciRobotRun, StateFaults, run};
pub use settings::RobotSettings;
