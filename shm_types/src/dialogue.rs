//! The language side: the user's query, the robot's questions and the user's answers.

use crate::grounding::MAX_OBJECTS;
use crate::latency::LatencyTrail;
use crate::text::Text;
use crate::validate::{Rejection, Validate, count, index};
use crate::vocabulary::{Attribute, MAX_ATTRIBUTE_VALUES};
use crate::wire_code::WireCode;
use iceoryx2::prelude::ZeroCopySend;

/// `pointed_object` of a question that points at nothing.
pub const NO_OBJECT: u32 = u32::MAX;

/// "Give me the apple": what the user asked for.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("igrasp.Query.v2")]
#[repr(C)]
pub struct Query {
    /// Identifier of the query, unique per run; ties grounding, questions and answers to it.
    pub query_id: u64,
    /// 0 for what the user asked; the planner asks for grounding again with the user's new
    /// description of the same target as revisions 1, 2, ...
    pub revision: u32,
    /// Zero.
    pub reserved: u32,
    /// Pipeline stamps.
    pub trail: LatencyTrail,
    /// The utterance.
    pub text: Text,
}

impl Validate for Query {
    fn validate(&self) -> Result<(), Rejection> {
        self.text.checked("query.text").map(drop)
    }
}

crate::wire_code! {
    /// What a question asks.
    pub enum QuestionKind {
        /// "What is the colour of your target, red or green?": AskAttr(attribute).
        AskAttribute = 1,
        /// "Do you mean this one?" while pointing at `pointed_object`: AskPoint.
        AskPoint = 2,
        /// "Is it the red one at the top-left?" about `pointed_object`: a yes/no description
        /// question (INGRESS- and REG-style baselines); `offered_values` holds one value per
        /// attribute in [`Attribute::ALL`] order.
        AskDescribe = 3,
        /// Not a question: the robot says why it will not do something ("I can't pick that one
        /// up: it is wider than my gripper"), pointing at `pointed_object` or at nothing
        /// ([`NO_OBJECT`]). Expects no answer.
        Inform = 4,
    }
}

/// A question the robot puts to the user.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("igrasp.DialogueQuestion.v1")]
#[repr(C)]
pub struct DialogueQuestion {
    /// The query being disambiguated.
    pub query_id: u64,
    /// Turn number within the query, from 0.
    pub question_id: u64,
    /// Pipeline stamps.
    pub trail: LatencyTrail,
    /// Index of the object pointed at or described, into the grounding result's objects;
    /// [`NO_OBJECT`] for attribute questions.
    pub pointed_object: u32,
    /// A [`QuestionKind`] code.
    pub kind: u8,
    /// An [`Attribute`] code (meaningful for [`QuestionKind::AskAttribute`]).
    pub attribute: u8,
    /// Number of valid entries in `offered_values`.
    pub n_offered: u8,
    /// Zero.
    pub reserved: u8,
    /// Indices into the attribute's vocabulary of the values offered ("red or green").
    pub offered_values: [u8; MAX_ATTRIBUTE_VALUES],
    /// The question as spoken.
    pub text: Text,
}

impl Default for DialogueQuestion {
    fn default() -> Self {
        Self {
            query_id: 0,
            question_id: 0,
            trail: LatencyTrail::default(),
            pointed_object: NO_OBJECT,
            kind: QuestionKind::AskPoint as u8,
            attribute: 0,
            n_offered: 0,
            reserved: 0,
            offered_values: [0; MAX_ATTRIBUTE_VALUES],
            text: Text::default(),
        }
    }
}

impl DialogueQuestion {
    /// The question's kind (validated samples always have one).
    pub fn kind(&self) -> Result<QuestionKind, Rejection> {
        QuestionKind::decode("question.kind", self.kind)
    }

    /// The offered value indices.
    pub fn offered(&self) -> &[u8] {
        &self.offered_values[..(self.n_offered as usize).min(MAX_ATTRIBUTE_VALUES)]
    }
}

impl Validate for DialogueQuestion {
    fn validate(&self) -> Result<(), Rejection> {
        self.text.checked("question.text")?;
        count(
            "question.n_offered",
            u64::from(self.n_offered),
            MAX_ATTRIBUTE_VALUES,
        )?;
        match self.kind()? {
            QuestionKind::AskAttribute => {
                let attribute = Attribute::decode("question.attribute", self.attribute)?;
                for &v in self.offered() {
                    index(
                        "question.offered_values",
                        u64::from(v),
                        attribute.values().len(),
                    )?;
                }
            }
            QuestionKind::AskPoint => index(
                "question.pointed_object",
                u64::from(self.pointed_object),
                MAX_OBJECTS,
            )?,
            QuestionKind::Inform if self.pointed_object != NO_OBJECT => index(
                "question.pointed_object",
                u64::from(self.pointed_object),
                MAX_OBJECTS,
            )?,
            QuestionKind::Inform => {}
            QuestionKind::AskDescribe => {
                index(
                    "question.pointed_object",
                    u64::from(self.pointed_object),
                    MAX_OBJECTS,
                )?;
                count(
                    "question.n_offered",
                    u64::from(self.n_offered),
                    Attribute::ALL.len(),
                )?;
                for (&v, attribute) in self.offered().iter().zip(Attribute::ALL) {
                    index(
                        "question.offered_values",
                        u64::from(v),
                        attribute.values().len(),
                    )?;
                }
            }
        }
        Ok(())
    }
}

crate::wire_code! {
    /// What an answer says.
    pub enum AnswerKind {
        /// An attribute value: `value` indexes the vocabulary of `attribute`.
        AttributeValue = 1,
        /// Yes.
        Yes = 2,
        /// No.
        No = 3,
        /// Words to be parsed by the planner (what a person says or types); `text` holds them.
        /// Every user sends this; the coded kinds are for tools that already know the meaning.
        Unparsed = 4,
    }
}

/// The user's answer to a question.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("igrasp.DialogueAnswer.v1")]
#[repr(C)]
pub struct DialogueAnswer {
    /// The query being disambiguated.
    pub query_id: u64,
    /// The question answered.
    pub question_id: u64,
    /// Pipeline stamps (copied from the question, `Asked` stamped on answering).
    pub trail: LatencyTrail,
    /// An [`AnswerKind`] code.
    pub kind: u8,
    /// An [`Attribute`] code (for [`AnswerKind::AttributeValue`]).
    pub attribute: u8,
    /// Index into the attribute's vocabulary (for [`AnswerKind::AttributeValue`]).
    pub value: u8,
    /// Zero; keeps the layout free of implicit padding.
    pub reserved: [u8; 5],
    /// The answer as spoken.
    pub text: Text,
}

impl Default for DialogueAnswer {
    fn default() -> Self {
        Self {
            query_id: 0,
            question_id: 0,
            trail: LatencyTrail::default(),
            kind: AnswerKind::Unparsed as u8,
            attribute: 0,
            value: 0,
            reserved: [0; 5],
            text: Text::default(),
        }
    }
}

impl DialogueAnswer {
    /// The answer's kind.
    pub fn kind(&self) -> Result<AnswerKind, Rejection> {
        AnswerKind::decode("answer.kind", self.kind)
    }
}

impl Validate for DialogueAnswer {
    fn validate(&self) -> Result<(), Rejection> {
        self.text.checked("answer.text")?;
        if self.kind()? == AnswerKind::AttributeValue {
            let attribute = Attribute::decode("answer.attribute", self.attribute)?;
            index(
                "answer.value",
                u64::from(self.value),
                attribute.values().len(),
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn color_question(offered: &[u8]) -> DialogueQuestion {
        let mut q = DialogueQuestion {
            kind: QuestionKind::AskAttribute as u8,
            attribute: Attribute::Color as u8,
            n_offered: offered.len() as u8,
            ..Default::default()
        };
        q.offered_values[..offered.len()].copy_from_slice(offered);
        q
    }

    #[test]
    fn questions_check_codes_and_indices() {
        assert!(color_question(&[2, 4]).validate().is_ok());
        assert!(matches!(
            color_question(&[2, 10]).validate(),
            Err(Rejection::IndexOutOfRange {
                field: "question.offered_values",
                value: 10,
                len: 10
            })
        ));
        let mut q = color_question(&[2]);
        q.attribute = 9;
        assert!(matches!(
            q.validate(),
            Err(Rejection::UnknownCode {
                field: "question.attribute",
                ..
            })
        ));
        q.kind = 0;
        assert!(matches!(
            q.validate(),
            Err(Rejection::UnknownCode {
                field: "question.kind",
                ..
            })
        ));
        let point = DialogueQuestion {
            kind: QuestionKind::AskPoint as u8,
            pointed_object: 32,
            ..Default::default()
        };
        assert!(matches!(
            point.validate(),
            Err(Rejection::IndexOutOfRange {
                field: "question.pointed_object",
                ..
            })
        ));
        let mut many = color_question(&[]);
        many.n_offered = 17;
        assert!(matches!(
            many.validate(),
            Err(Rejection::CountOutOfRange { .. })
        ));
    }

    #[test]
    fn answers_check_value_against_vocabulary() {
        let mut a = DialogueAnswer {
            kind: AnswerKind::AttributeValue as u8,
            attribute: Attribute::Location as u8,
            value: 8,
            ..Default::default()
        };
        assert!(a.validate().is_ok());
        a.value = 9;
        assert!(matches!(
            a.validate(),
            Err(Rejection::IndexOutOfRange {
                field: "answer.value",
                ..
            })
        ));
        a.kind = AnswerKind::Yes as u8;
        assert!(a.validate().is_ok());
        a.text.bytes[0] = 0xc3;
        a.text.len = 1;
        assert!(matches!(a.validate(), Err(Rejection::InvalidUtf8 { .. })));
    }
}
