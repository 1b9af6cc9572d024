//! The belief over candidate objects: which one the user means.

use crate::model::{Action, Answer, ObservationModel, argmax};
use shm_types::MAX_OBJECTS;

/// Below this normaliser an update is refused and the belief kept (the answer was, under the
/// model, all but impossible; dividing by it would amplify rounding into certainty).
pub const MIN_NORMALISER: f64 = 1e-12;

/// A probability distribution over at most [`MAX_OBJECTS`] objects, stored inline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Belief {
    n: usize,
    p: [f64; MAX_OBJECTS],
}

impl Belief {
    /// b0 from target scores: `max(s, 0)` normalised; uniform when every score is <= 0.
    /// Scores beyond [`MAX_OBJECTS`] are ignored.
    pub fn from_scores(scores: &[f64]) -> Self {
        let n = scores.len().min(MAX_OBJECTS);
        let mut p = [0.0; MAX_OBJECTS];
        let mut sum = 0.0;
        for (pi, &s) in p.iter_mut().zip(&scores[..n]) {
            *pi = if s > 0.0 { s } else { 0.0 };
            sum += *pi;
        }
        if sum > 0.0 {
            p[..n].iter_mut().for_each(|v| *v /= sum);
        } else {
            p[..n].iter_mut().for_each(|v| *v = 1.0 / n as f64);
        }
        Self { n, p }
    }

    /// Number of objects.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether there are no objects.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The probabilities.
    pub fn probabilities(&self) -> &[f64] {
        &self.p[..self.n]
    }

    /// The inline array (entries past `len` are 0).
    pub fn as_array(&self) -> &[f64; MAX_OBJECTS] {
        &self.p
    }

    /// x_b = argmax b (lowest index on ties) and its probability.
    pub fn best(&self) -> (usize, f64) {
        argmax(self.probabilities())
    }

    /// b'(x) = w(x) b(x) / Z. Returns false, leaving the belief unchanged, when
    /// Z < [`MIN_NORMALISER`].
    pub fn reweight(&mut self, w: impl Fn(usize) -> f64) -> bool {
        let mut next = [0.0; MAX_OBJECTS];
        let mut z = 0.0;
        for x in 0..self.n {
            next[x] = w(x) * self.p[x];
            z += next[x];
        }
        if z.is_nan() || z < MIN_NORMALISER {
            return false;
        }
        for x in 0..self.n {
            self.p[x] = next[x] / z;
        }
        true
    }

    /// Updates with the answer to a question under `model`; `false` if the update was refused
    /// (normaliser too small, or the answer does not fit the question).
    pub fn update(&mut self, model: &ObservationModel, action: Action, answer: Answer) -> bool {
        match (action, answer) {
            (Action::AskAttribute(a), Answer::Value(o))
                if a < model.n_attributes && o < model.attributes[a].m =>
            {
                let l = &model.attributes[a].likelihood[o];
                self.reweight(|x| l[x])
            }
            (Action::AskPoint(i), Answer::Yes | Answer::No) => {
                let yes = model.point_yes;
                let said_yes = answer == Answer::Yes;
                self.reweight(|x| if (x == i) == said_yes { yes } else { 1.0 - yes })
            }
            (Action::Describe(i), Answer::Yes | Answer::No) if i < self.n => {
                let row = &model.describe_yes[i];
                let said_yes = answer == Answer::Yes;
                self.reweight(|x| if said_yes { row[x] } else { 1.0 - row[x] })
            }
            _ => false,
        }
    }

    /// Removes object `i` from the candidates (REG's "no"); uniform over the rest if nothing is
    /// left with weight.
    pub fn reject(&mut self, i: usize) {
        if i >= self.n {
            return;
        }
        if !self.reweight(|x| if x == i { 0.0 } else { 1.0 }) && self.n > 1 {
            let share = 1.0 / (self.n - 1) as f64;
            for x in 0..self.n {
                self.p[x] = if x == i { 0.0 } else { share };
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn initial_belief_clips_negative_scores_and_falls_back_to_uniform() {
        assert_eq!(
            Belief::from_scores(&[0.5, -1.0, 1.5]).probabilities(),
            &[0.25, 0.0, 0.75]
        );
        assert_eq!(
            Belief::from_scores(&[-0.5, 0.0, -2.0, -1.0]).probabilities(),
            &[0.25; 4]
        );
        assert_eq!(
            Belief::from_scores(&[0.2, 0.2]).best(),
            (0, 0.5),
            "ties go to the lowest index"
        );
    }

    #[test]
    fn an_impossible_answer_leaves_the_belief_unchanged() {
        let mut b = Belief::from_scores(&[1.0, 0.0]);
        let before = b;
        assert!(!b.reweight(|x| if x == 0 { 0.0 } else { 1.0 }));
        assert_eq!(b, before);
    }

    #[test]
    fn reject_removes_an_object() {
        let mut b = Belief::from_scores(&[0.5, 0.25, 0.25]);
        b.reject(0);
        assert_eq!(b.probabilities(), &[0.0, 0.5, 0.5]);
        let mut only = Belief::from_scores(&[1.0, 0.0, 0.0]);
        only.reject(0);
        assert_eq!(only.probabilities(), &[0.0, 0.5, 0.5]);
    }

    proptest! {
        #[test]
        fn updates_keep_a_distribution(
            scores in prop::collection::vec(-1.0f64..2.0, 1..MAX_OBJECTS),
            weights in prop::collection::vec(0.0f64..1.0, MAX_OBJECTS),
        ) {
            let mut b = Belief::from_scores(&scores);
            let check = |b: &Belief| {
                let sum: f64 = b.probabilities().iter().sum();
                prop_assert!((sum - 1.0).abs() < 1e-9, "sum {}", sum);
                prop_assert!(b.probabilities().iter().all(|p| *p >= 0.0 && p.is_finite()));
                Ok(())
            };
            check(&b)?;
            b.reweight(|x| weights[x]);
            check(&b)?;
            b.reject(0);
            check(&b)?;
        }
    }
}
