//! The five disambiguation methods behind one interface, so the benchmark plays them on the same
//! episodes with the same user.

use crate::attr_pomdp::AttrPomdp;
use crate::belief::Belief;
use crate::model::{Action, Answer, ObservationModel};
use crate::object_pomdp::{ObjectPomdp, ObjectQuestions};
use igrasp_config::PlannerConfig;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// What a policy knows about the dialogue so far.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct History {
    /// Questions asked.
    pub questions: u32,
    /// Bit mask of attributes already asked.
    pub used_attributes: u32,
}

/// A disambiguation method.
pub trait Policy {
    /// The next action. Must not allocate (the planner's real-time budget).
    fn decide(&mut self, model: &ObservationModel, belief: &Belief, history: &History) -> Action;

    /// Folds an answer into the belief (by default the shared observation model).
    fn observe(
        &mut self,
        model: &ObservationModel,
        belief: &mut Belief,
        action: Action,
        answer: Answer,
    ) {
        belief.update(model, action, answer);
    }

    /// The grasp of object `i` failed (the dialogue has lowered or removed it in the belief).
    fn grasp_failed(&mut self, _i: usize) {}

    /// Starts a new episode.
    fn reset(&mut self) {}
}

/// The methods of the benchmark.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Method {
    /// Attr-POMDP (this paper).
    Attr,
    /// FETCH-POMDP: point at any object.
    Fetch,
    /// INGRESS-POMDP: point at or describe any object.
    Ingress,
    /// Random questions from Attr-POMDP's set until confident.
    Randask,
    /// Describe the most likely remaining object until the user confirms.
    Reg,
}

impl Method {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Method::Attr => "attr",
            Method::Fetch => "fetch",
            Method::Ingress => "ingress",
            Method::Randask => "randask",
            Method::Reg => "reg",
        }
    }

    /// The policy, configured; `seed` drives RandAsk's choices.
    pub fn policy(self, config: &PlannerConfig, seed: u64) -> Box<dyn Policy> {
        match self {
            Method::Attr => Box::new(AttrPomdp::new(config)),
            Method::Fetch => Box::new(ObjectPomdp::new(config, ObjectQuestions::Point)),
            Method::Ingress => {
                Box::new(ObjectPomdp::new(config, ObjectQuestions::PointAndDescribe))
            }
            Method::Randask => Box::new(RandAsk::new(config, seed)),
            Method::Reg => Box::new(Reg::default()),
        }
    }
}

impl Policy for AttrPomdp {
    fn decide(&mut self, model: &ObservationModel, belief: &Belief, history: &History) -> Action {
        AttrPomdp::decide(self, model, belief, history.used_attributes)
    }
}

impl Policy for ObjectPomdp {
    fn decide(&mut self, model: &ObservationModel, belief: &Belief, _: &History) -> Action {
        ObjectPomdp::decide(self, model, belief)
    }
}

/// RandAsk: a uniformly random question among Attr-POMDP's available ones (attributes not yet
/// asked, and pointing at x_b) until max(b) reaches the confidence, then grasp x_b.
#[derive(Debug, Clone)]
pub struct RandAsk {
    confidence: f64,
    rng: ChaCha8Rng,
}

impl RandAsk {
    /// With the configured confidence and a seeded random source.
    pub fn new(config: &PlannerConfig, seed: u64) -> Self {
        Self {
            confidence: config.randask_confidence,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }
}

impl Policy for RandAsk {
    fn decide(&mut self, model: &ObservationModel, belief: &Belief, history: &History) -> Action {
        let (xb, max) = belief.best();
        if max >= self.confidence {
            return Action::Grasp(xb);
        }
        let open = (0..model.n_attributes)
            .filter(|a| history.used_attributes & (1 << a) == 0)
            .count();
        let pick = self.rng.random_range(0..=open);
        match (0..model.n_attributes)
            .filter(|a| history.used_attributes & (1 << a) == 0)
            .nth(pick)
        {
            Some(a) => Action::AskAttribute(a),
            None => Action::AskPoint(xb),
        }
    }
}

/// REG: "do you mean the <top colour> one at the <top location>?" about the most likely object
/// not yet rejected; yes grasps it, no rejects it.
#[derive(Debug, Clone, Copy, Default)]
pub struct Reg {
    confirmed: Option<usize>,
    rejected: u32,
}

impl Policy for Reg {
    fn decide(&mut self, _: &ObservationModel, belief: &Belief, _: &History) -> Action {
        if let Some(i) = self.confirmed {
            return Action::Grasp(i);
        }
        let p = belief.probabilities();
        let candidate = (0..p.len()).filter(|i| self.rejected & (1 << i) == 0).fold(
            None,
            |best: Option<usize>, i| match best {
                Some(b) if p[b] >= p[i] => Some(b),
                _ => Some(i),
            },
        );
        match candidate {
            Some(i) => Action::Describe(i),
            None => Action::Grasp(belief.best().0),
        }
    }

    fn observe(
        &mut self,
        _: &ObservationModel,
        belief: &mut Belief,
        action: Action,
        answer: Answer,
    ) {
        if let Action::Describe(i) = action {
            match answer {
                Answer::Yes => self.confirmed = Some(i),
                _ => {
                    self.rejected |= 1 << i;
                    belief.reject(i);
                }
            }
        }
    }

    /// A confirmed object that could not be grasped is no longer the one to grasp.
    fn grasp_failed(&mut self, i: usize) {
        if self.confirmed == Some(i) {
            self.confirmed = None;
            self.rejected |= 1 << i;
        }
    }

    fn reset(&mut self) {
        *self = Self::default();
    }
}
