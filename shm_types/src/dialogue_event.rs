//! What the dialogue did and believed, one sample a turn: for logs, the evaluation harness, the
//! latency profile and the pictures of a run (belief bars over time). The planner publishes it;
//! nothing on the robot's control path reads it.

use crate::grounding::MAX_OBJECTS;
use crate::text::Text;
use crate::validate::{Rejection, Validate, count, finite, index, within};
use crate::wire_code::WireCode;
use iceoryx2::prelude::ZeroCopySend;

crate::wire_code! {
    /// What happened in the dialogue.
    pub enum DialogueEventKind {
        /// A query's dialogue started from its first grounding; `belief` is b0.
        Started = 1,
        /// The robot asked `text` (about `object` when it points or describes).
        Asked = 2,
        /// The robot heard `text`; `belief` is the belief after it.
        Heard = 3,
        /// The answer was a new description: grounding again with `text`.
        Regrounding = 4,
        /// The re-grounding came back and was fused; `belief` is the belief after it.
        Regrounded = 5,
        /// The robot goes to grasp `object`.
        Grasping = 6,
        /// The grasp of `object` failed (`text` says why); the dialogue goes on.
        GraspFailed = 7,
        /// The grasp of `object` succeeded: the dialogue is over.
        Grasped = 8,
        /// The robot will not grasp `object` (`text` says why): the dialogue is over.
        Declined = 9,
        /// The robot gave up (`text` says why) and goes home: the dialogue is over.
        GaveUp = 10,
    }
}

impl DialogueEventKind {
    /// Whether the dialogue ends with this event.
    pub fn ends(self) -> bool {
        matches!(self, Self::Grasped | Self::Declined | Self::GaveUp)
    }
}

/// One event of a dialogue with the belief at that moment.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("igrasp.DialogueEvent.v1")]
#[repr(C)]
pub struct DialogueEvent {
    /// The query of the dialogue.
    pub query_id: u64,
    /// When the planner published it, CLOCK_MONOTONIC ns.
    pub time_ns: u64,
    /// A [`DialogueEventKind`] code.
    pub kind: u8,
    /// Zero.
    pub reserved: [u8; 3],
    /// Questions asked so far in this dialogue.
    pub questions: u32,
    /// Index of the object the event is about, into the grounding's objects;
    /// [`crate::NO_OBJECT`] for none.
    pub object: u32,
    /// Number of valid entries in `belief` and `centroid_in_base_m`.
    pub n_objects: u32,
    /// The belief over the candidates (sums to 1 over `n_objects`).
    pub belief: [f64; MAX_OBJECTS],
    /// Each candidate's centroid in the robot base frame, m, as the dialogue grounded it.
    pub centroid_in_base_m: [[f64; 3]; MAX_OBJECTS],
    /// The words asked or heard, or why.
    pub text: Text,
}

impl Default for DialogueEvent {
    fn default() -> Self {
        Self {
            query_id: 0,
            time_ns: 0,
            kind: DialogueEventKind::Started as u8,
            reserved: [0; 3],
            questions: 0,
            object: crate::NO_OBJECT,
            n_objects: 0,
            belief: [0.0; MAX_OBJECTS],
            centroid_in_base_m: [[0.0; 3]; MAX_OBJECTS],
            text: Text::default(),
        }
    }
}

impl DialogueEvent {
    /// The event's kind (validated samples always have one).
    pub fn kind(&self) -> Result<DialogueEventKind, Rejection> {
        DialogueEventKind::decode("event.kind", self.kind)
    }

    /// The belief over the valid candidates.
    pub fn belief(&self) -> &[f64] {
        &self.belief[..(self.n_objects as usize).min(MAX_OBJECTS)]
    }

    /// The object the event is about, if any.
    pub fn object(&self) -> Option<usize> {
        (self.object != crate::NO_OBJECT).then_some(self.object as usize)
    }
}

impl Validate for DialogueEvent {
    fn validate(&self) -> Result<(), Rejection> {
        self.kind()?;
        self.text.checked("event.text")?;
        count("event.n_objects", u64::from(self.n_objects), MAX_OBJECTS)?;
        if self.object != crate::NO_OBJECT {
            index(
                "event.object",
                u64::from(self.object),
                self.n_objects as usize,
            )?;
        }
        let n = self.n_objects as usize;
        within("event.belief", &self.belief[..n], 0.0, 1.0)?;
        finite(
            "event.centroid_in_base_m",
            self.centroid_in_base_m[..n].as_flattened(),
        )
    }
}
