//! # perception_proc
//!
//! Turns RGB-D frames into [`GroundingResult`](shm_types::GroundingResult)s:
//! [`Segmenter`] finds objects standing on the table from depth alone (class-agnostic objectness,
//! so unknown objects are found too), [`color`] gives each a colour distribution, and the
//! location row comes from its image position.
//!
//! Target scores s(x | q) come from the grounding model (ONNX via `ort`, a later issue); until it
//! is wired in, every object scores 1, which is the paper's "no prior" case: the planner starts
//! from a uniform belief and must disambiguate by asking.

pub mod color;
mod segmenter;

pub use segmenter::{Segmenter, SegmenterConfig};
