//! # planner_proc
//!
//! The dialogue side of igrasp: the Attr-POMDP planner ([`AttrPomdp`]), the four baselines it is
//! compared with ([`ObjectPomdp`] for FETCH and INGRESS, [`RandAsk`], [`Reg`]), the episode format
//! and generator, and the simulation that plays them ([`simulation`]). Searches allocate nothing
//! and keep their beliefs in fixed arrays sized for [`shm_types::MAX_OBJECTS`].
//!
//! The `disambig` binary generates episodes, benchmarks the methods on them and prints Q-values;
//! the `planner_proc` binary follows the live pipeline.

mod attr_pomdp;
pub mod belief;
mod dialogue;
pub mod episode;
pub mod generator;
pub mod model;
mod object_pomdp;
pub mod policy;
pub mod prepared;
mod scene_summary;
mod search;
pub mod simulation;

pub use attr_pomdp::{AttrPomdp, AttrQValues};
pub use belief::Belief;
pub use dialogue::{Dialogue, DialogueStep};
pub use object_pomdp::{ObjectPomdp, ObjectQuestions};
pub use policy::{History, Method, Policy, RandAsk, Reg};
pub use prepared::PreparedEpisode;
pub use scene_summary::SceneSummary;
