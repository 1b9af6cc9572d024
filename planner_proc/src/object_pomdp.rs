//! FETCH-POMDP and INGRESS-POMDP: belief-tree searches whose questions are about individual
//! objects, so every node has O(n) actions and a depth-d search costs O(n^d) updates.
//!
//! FETCH: Point(i) for every object ("this one?", yes/no) and Grasp(i) for every object.
//! INGRESS: FETCH's actions plus Describe(i) ("the <top colour of i> one at the <top location
//! of i>?"), p(yes | x) = 0.01 + 0.98 P(colour_x = c_i) P(location_x = l_i).

use crate::belief::Belief;
use crate::model::{Action, ObservationModel, Rewards, argmax};
use crate::search::{Best, Beta, branch, weigh};
use igrasp_config::PlannerConfig;

/// Which object-level POMDP.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObjectQuestions {
    /// Pointing only (FETCH-POMDP).
    Point,
    /// Pointing and describing (INGRESS-POMDP).
    PointAndDescribe,
}

/// FETCH- or INGRESS-POMDP.
#[derive(Debug, Clone, Copy)]
pub struct ObjectPomdp {
    rewards: Rewards,
    depth: u32,
    questions: ObjectQuestions,
}

impl ObjectPomdp {
    /// The planner with the configured rewards and depth.
    pub fn new(config: &PlannerConfig, questions: ObjectQuestions) -> Self {
        Self {
            rewards: Rewards::from_config(config),
            depth: config.depth,
            questions,
        }
    }

    /// Every root action with its Q-value, in preference order: Grasp(0..n), Point(0..n),
    /// then Describe(0..n) for INGRESS.
    pub fn q_values(&self, model: &ObservationModel, belief: &Belief) -> Vec<(Action, f64)> {
        let mut out = Vec::with_capacity(3 * model.n);
        self.for_each_root_action(model, belief, |a, q| out.push((a, q)));
        out
    }

    /// The best action (ties as in [`ObjectPomdp::q_values`] order). Allocation-free.
    pub fn decide(&self, model: &ObservationModel, belief: &Belief) -> Action {
        let mut best = Best::new();
        self.for_each_root_action(model, belief, |a, q| best.offer(a, q));
        best.choice
            .map_or(Action::Grasp(belief.best().0), |(a, _)| a)
    }

    fn for_each_root_action(
        &self,
        m: &ObservationModel,
        belief: &Belief,
        mut visit: impl FnMut(Action, f64),
    ) {
        let beta = belief.as_array();
        for i in 0..m.n {
            visit(Action::Grasp(i), self.rewards.grasp_value(beta[i], 1.0));
        }
        if self.depth == 0 {
            return;
        }
        for i in 0..m.n {
            visit(Action::AskPoint(i), self.point(m, beta, 1.0, self.depth, i));
        }
        if self.questions == ObjectQuestions::PointAndDescribe {
            for i in 0..m.n {
                visit(
                    Action::Describe(i),
                    self.describe(m, beta, 1.0, self.depth, i),
                );
            }
        }
    }

    fn value(&self, m: &ObservationModel, beta: &Beta, mass: f64, depth: u32) -> f64 {
        let (_, max) = argmax(&beta[..m.n]);
        let mut best = self.rewards.grasp_value(max, mass);
        if depth == 0 {
            return best;
        }
        for i in 0..m.n {
            best = best.max(self.point(m, beta, mass, depth, i));
        }
        if self.questions == ObjectQuestions::PointAndDescribe {
            for i in 0..m.n {
                best = best.max(self.describe(m, beta, mass, depth, i));
            }
        }
        best
    }

    fn yes_no(
        &self,
        m: &ObservationModel,
        beta: &Beta,
        mass: f64,
        depth: u32,
        reward: f64,
        yes: impl Fn(usize) -> f64,
    ) -> f64 {
        let mut child = [0.0; shm_types::MAX_OBJECTS];
        let mut q = reward * mass;
        let yes_mass = weigh(beta, m.n, &yes, &mut child);
        q += branch(beta, mass, &child, yes_mass, |b, z| {
            self.value(m, b, z, depth - 1)
        });
        let no_mass = weigh(beta, m.n, |x| 1.0 - yes(x), &mut child);
        q + branch(beta, mass, &child, no_mass, |b, z| {
            self.value(m, b, z, depth - 1)
        })
    }

    fn point(&self, m: &ObservationModel, beta: &Beta, mass: f64, depth: u32, i: usize) -> f64 {
        let p = m.point_yes;
        self.yes_no(m, beta, mass, depth, self.rewards.ask_point, |x| {
            if x == i { p } else { 1.0 - p }
        })
    }

    fn describe(&self, m: &ObservationModel, beta: &Beta, mass: f64, depth: u32, i: usize) -> f64 {
        let row = &m.describe_yes[i];
        self.yes_no(m, beta, mass, depth, self.rewards.describe, |x| row[x])
    }
}
