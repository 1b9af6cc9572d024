//! # sim
//!
//! The simulation side of igrasp, each part a stage with no I/O so tests drive it directly:
//! - [`FakeArm`]: a Panda at its 1 kHz torque interface, with the real robot's packet-loss rules
//!   and latched reflexes, on rapier3d physics ([`rapier_arm`], [`rapier_scene`]: the URDF, the
//!   table and the scene's objects as rigid bodies) or on the controller's own model
//!   ([`model_arm`]), with a Franka Hand ([`FrankaHand`]);
//! - [`Catalog`]: the household objects the world is made of (`sim/catalog.toml`);
//! - [`Scene`]: a tabletop of catalog objects, from a file or a seed, and its ground truth;
//! - [`Renderer`]: an RGB-D camera looking at it, parry3d ray casts with a D415's noise
//!   ([`SensorNoise`]); [`recorded`] replays one's own captures instead;
//! - [`referring`]: the expressions a person would use for an object of a scene;
//! - [`SimulatedUser`]: answers the robot's questions about a target it knows.
//!
//! - [`truth_grasp`]: grasps and obstacles from the ground truth, for runs without perception.
//!
//! The `sim` binary runs each as a process ([`roles`]): `sim arm` ([`arm_run`]: the robot's 1 kHz clock, real
//! time or lockstep, the object poses on `igrasp/sim/poses`), `sim camera` (frames of the objects
//! where they are, and the ground truth on `igrasp/sim/truth`), `sim user` (reads its target from
//! the truth), `sim fci-robot` ([`fci`]: the same world behind the Franka Control Interface).

pub mod arm_engine;
pub mod arm_run;
pub mod catalog;
mod fake_arm;
pub mod fci;
mod file_error;
pub mod hand;
pub mod model_arm;
pub mod rapier_arm;
pub mod rapier_scene;
pub mod recorded;
pub mod referring;
mod renderer;
pub mod roles;
mod scene;
pub mod solid;
pub mod truth_grasp;
pub mod user;

pub use arm_engine::ArmEngine;
pub use catalog::{Catalog, CatalogEntry, CatalogError};
pub use fake_arm::{
    ArmCounters, ArmMode, COLLISION_FORCE_N, CommandDrops, DropPatternError, FakeArm, FakeArmError,
    PushError, ReflexRecord, TcpPush,
};
pub use file_error::FileError;
pub use hand::FrankaHand;
pub use model_arm::GraspableObject;
pub use rapier_scene::{ContactForces, ObjectPose};
pub use renderer::{Renderer, SensorNoise, frame_header, render};
pub use scene::{DEFAULT_SCENE_TOML, Scene, SceneError, SceneLayout, SceneObject, Table, moved};
pub use user::{NoTarget, SimulatedUser, TargetTruth};
