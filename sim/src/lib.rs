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
pub mod catalog;
mod fake_arm;
mod file_error;
pub mod recorded;
pub mod referring;
mod renderer;
mod scene;
pub mod solid;
mod user;

pub use catalog::{Catalog, CatalogEntry, CatalogError};
pub use fake_arm::{ArmMode, FakeArm, GraspableObject};
pub use file_error::FileError;
pub use renderer::{Renderer, SensorNoise, frame_header, render};
pub use scene::{DEFAULT_SCENE_TOML, Scene, SceneError, SceneLayout, SceneObject, Table};
pub use user::{SimulatedUser, TargetTruth};
