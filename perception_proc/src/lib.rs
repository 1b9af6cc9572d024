//! # perception_proc
//!
//! Turns RGB-D frames and the user's query into [`GroundingResult`](shm_types::GroundingResult)s,
//! in stages that do no I/O ([`Perception`] runs them in order):
//! - [`objectness`]: the table plane by RANSAC ([`plane`]), then what stands on it,
//!   class-agnostic, so unknown objects are found too;
//! - [`features`]: each object's colour histogram and image crop, as the model contract says;
//! - [`models`]: the grounding backend's ONNX models, run by ONNX Runtime through `ort`: colour
//!   probabilities, image and text embeddings;
//! - [`grounding`]: the score s(x | q) of every object from the query's subject, colour,
//!   location and relation parts;
//! - [`grasp`]: top-down grasp poses checked against the neighbours and the table.

pub mod features;
pub mod frame_refusals;
pub mod grasp;
pub mod grounding;
pub mod models;
pub mod objectness;
mod pipeline;
pub mod plane;

pub use pipeline::{Perception, StageTimes, configured_camera};
