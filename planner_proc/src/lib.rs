//! # planner_proc
//!
//! The dialogue side of igrasp: the Attr-POMDP planner ([`AttrPomdp`]), the four baselines it is
//! compared with ([`ObjectPomdp`] for FETCH and INGRESS, [`RandAsk`], [`Reg`]), the episode format
//! and generator. Searches allocate nothing
//! and keep their beliefs in fixed arrays sized for [`shm_types::MAX_OBJECTS`].
//!
//! The `planner_proc` binary runs the live dialogue ([`Dialogue`]) on the robot; it links
//! nothing of the simulation. The offline benchmark (`disambig`) and the evaluation harness live
//! in the `igrasp` crate, beside the simulated user.

pub mod answer_parser;
mod attr_pomdp;
pub mod belief;
mod colour_words;
mod dialogue;
pub mod dialogue_speech;
pub mod episode;
pub mod generator;
pub mod model;
mod object_pomdp;
pub mod policy;
pub mod prepared;
mod scene_summary;
mod search;

pub use attr_pomdp::{AttrPomdp, AttrQValues};
pub use belief::Belief;
pub use dialogue::{Dialogue, DialogueStep, MAX_STALE_RESENDS};
pub use object_pomdp::{ObjectPomdp, ObjectQuestions};
pub use policy::{History, Method, Policy, RandAsk, Reg};
pub use prepared::PreparedEpisode;
pub use scene_summary::SceneSummary;
