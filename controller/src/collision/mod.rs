//! Collision checks of planned motions (parry3d): the arm's URDF primitives against the table,
//! each other, the scene's objects and the workspace box.

mod checker;
mod geometry;

pub use checker::{CollisionChecker, Contact, HeldObject, Obstacle, Surroundings};
pub use geometry::{LinkShape, link_shapes};
