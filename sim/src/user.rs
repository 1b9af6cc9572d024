//! The simulated user: answers the robot's questions about a target it knows, truthfully with
//! probability `reliability`, otherwise with a uniformly random other answer.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use shm_types::{
    AnswerKind, Attribute, DialogueAnswer, DialogueQuestion, QuestionKind, Text, WireCode,
};

/// What the user knows about the target.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TargetTruth {
    /// Index of the target's colour in [`shm_types::COLORS`].
    pub color: usize,
    /// Index of the target's location cell in [`shm_types::LOCATIONS`].
    pub location: usize,
}

impl TargetTruth {
    /// The true value of `attribute`.
    pub fn value(&self, attribute: Attribute) -> usize {
        match attribute {
            Attribute::Color => self.color,
            Attribute::Location => self.location,
        }
    }
}

/// A user with a fixed target and a seeded random source.
#[derive(Debug, Clone)]
pub struct SimulatedUser {
    truth: TargetTruth,
    reliability: f64,
    rng: ChaCha8Rng,
}

impl SimulatedUser {
    /// A user meaning the object with `truth`, truthful with probability `reliability`.
    pub fn new(truth: TargetTruth, reliability: f64, seed: u64) -> Self {
        Self {
            truth,
            reliability,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// Answers `question`. `target_index` is the index, among the objects the question refers
    /// to, of the user's target (`None` when the robot does not see it).
    pub fn answer(
        &mut self,
        question: &DialogueQuestion,
        target_index: Option<usize>,
    ) -> DialogueAnswer {
        let mut answer = DialogueAnswer {
            query_id: question.query_id,
            question_id: question.question_id,
            trail: question.trail,
            ..Default::default()
        };
        match question.kind() {
            Ok(QuestionKind::AskAttribute) => {
                match Attribute::decode("question.attribute", question.attribute) {
                    Ok(attribute) => {
                        let value = self.attribute_value(attribute);
                        answer.kind = AnswerKind::AttributeValue as u8;
                        answer.attribute = attribute.code();
                        answer.value = value as u8;
                        answer.text = Text::new(attribute.values()[value]);
                    }
                    Err(_) => answer.text = Text::new("I don't understand"),
                }
            }
            Ok(QuestionKind::AskPoint) => {
                let is_target = target_index == Some(question.pointed_object as usize);
                self.yes_no(&mut answer, is_target);
            }
            Ok(QuestionKind::AskDescribe) => {
                let fits = question
                    .offered()
                    .iter()
                    .zip(Attribute::ALL)
                    .all(|(&v, &a)| usize::from(v) == self.truth.value(a));
                self.yes_no(&mut answer, fits);
            }
            Ok(QuestionKind::Inform) => answer.text = Text::new("ok"),
            Err(_) => answer.text = Text::new("I don't understand"),
        }
        answer
    }

    fn truthful(&mut self) -> bool {
        self.rng.random::<f64>() < self.reliability
    }

    /// The target's true value of `attribute`, or with probability 1 - reliability a uniformly
    /// random other one.
    pub fn attribute_value(&mut self, attribute: Attribute) -> usize {
        self.noisy_value(self.truth.value(attribute), attribute.values().len())
    }

    /// `truth` among `m` values, or with probability 1 - reliability a uniformly random other
    /// value. The core of every attribute answer, for any attribute.
    pub fn noisy_value(&mut self, truth: usize, m: usize) -> usize {
        if m < 2 || self.truthful() {
            return truth;
        }
        let other = self.rng.random_range(0..m - 1);
        if other >= truth { other + 1 } else { other }
    }

    /// `truth`, or with probability 1 - reliability its negation: every yes/no answer.
    pub fn noisy_confirm(&mut self, truth: bool) -> bool {
        truth == self.truthful()
    }

    fn yes_no(&mut self, answer: &mut DialogueAnswer, truth: bool) {
        let says_yes = self.noisy_confirm(truth);
        answer.kind = if says_yes {
            AnswerKind::Yes
        } else {
            AnswerKind::No
        } as u8;
        answer.text = Text::new(if says_yes { "yes" } else { "no" });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shm_types::Validate;

    const TRUTH: TargetTruth = TargetTruth {
        color: 4,
        location: 2,
    };

    fn ask(attribute: Attribute) -> DialogueQuestion {
        DialogueQuestion {
            kind: QuestionKind::AskAttribute as u8,
            attribute: attribute as u8,
            ..Default::default()
        }
    }

    #[test]
    fn a_reliable_user_tells_the_truth() {
        let mut user = SimulatedUser::new(TRUTH, 1.0, 7);
        let a = user.answer(&ask(Attribute::Color), None);
        assert_eq!(
            (a.kind(), a.value, a.text.as_str()),
            (Ok(AnswerKind::AttributeValue), 4, "green")
        );
        assert!(a.validate().is_ok());
        let point = DialogueQuestion {
            kind: QuestionKind::AskPoint as u8,
            pointed_object: 3,
            ..Default::default()
        };
        assert_eq!(user.answer(&point, Some(3)).kind(), Ok(AnswerKind::Yes));
        assert_eq!(user.answer(&point, Some(1)).kind(), Ok(AnswerKind::No));
        let mut describe = DialogueQuestion {
            kind: QuestionKind::AskDescribe as u8,
            pointed_object: 0,
            n_offered: 2,
            ..Default::default()
        };
        describe.offered_values[..2].copy_from_slice(&[4, 2]);
        assert_eq!(user.answer(&describe, None).kind(), Ok(AnswerKind::Yes));
        describe.offered_values[1] = 5;
        assert_eq!(user.answer(&describe, None).kind(), Ok(AnswerKind::No));
    }

    #[test]
    fn noise_rate_matches_reliability_and_never_repeats_the_truth_when_lying() {
        let mut user = SimulatedUser::new(TRUTH, 0.8, 11);
        let n = 20_000;
        let mut wrong = 0;
        for _ in 0..n {
            let v = user.attribute_value(Attribute::Location);
            assert!(v < 9);
            wrong += usize::from(v != 2);
        }
        let rate = wrong as f64 / n as f64;
        assert!((rate - 0.2).abs() < 0.015, "{rate}");
    }

    #[test]
    fn same_seed_same_answers() {
        let run = |seed| {
            let mut user = SimulatedUser::new(TRUTH, 0.5, seed);
            (0..50)
                .map(|_| user.attribute_value(Attribute::Color))
                .collect::<Vec<_>>()
        };
        assert_eq!(run(3), run(3));
        assert_ne!(run(3), run(4));
    }
}
