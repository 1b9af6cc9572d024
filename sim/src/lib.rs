//! # sim
//!
//! The simulation side of igrasp, each part a stage with no I/O so tests drive it directly:
//! - [`FakeArm`]: a Panda at its 1 kHz torque interface, with the real robot's packet-loss rules
//!   and latched reflexes;
//! - [`Scene`] and [`render`]: a synthetic tabletop and an RGB-D camera looking at it;
//! - [`SimulatedUser`]: answers the robot's questions about a target it knows.
//!
//! The `sim` binary runs each as a process: `sim arm`, `sim camera`, `sim user`.

pub mod arm_model;
mod fake_arm;
mod renderer;
mod scene;
mod user;

pub use fake_arm::{ArmMode, FakeArm, GraspableObject};
pub use renderer::{frame_header, render};
pub use scene::{DEFAULT_SCENE_TOML, Scene, SceneError, SceneObject, Table};
pub use user::{SimulatedUser, TargetTruth};
