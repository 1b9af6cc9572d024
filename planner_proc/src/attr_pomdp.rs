//! Attr-POMDP: belief-tree search over attribute questions, a pointing question about the most
//! likely object, and grasping it (paper section "Attribute-Guided Disambiguation").
//!
//! V(b, 0) = E[grasp x_b]; V(b, d) = max(E[grasp x_b], max over available asks a of
//! R(a) + sum_o p(o | b, a) V(b'_{a,o}, d - 1)). Each attribute is asked at most once along a
//! path (and per episode: `used` marks those already asked). The number of actions per node does
//! not depend on the number of objects, so a decision costs O(n) per belief update: linear in n.
//! Memory: one belief array per tree level on the stack; nothing is allocated.

use crate::belief::Belief;
use crate::model::{Action, ObservationModel, Rewards, argmax};
use crate::search::{Best, Beta, branch, weigh};
use igrasp_config::PlannerConfig;

/// The Attr-POMDP planner.
#[derive(Debug, Clone, Copy)]
pub struct AttrPomdp {
    rewards: Rewards,
    depth: u32,
}

/// Root Q-values of Attr-POMDP.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttrQValues {
    /// x_b and Q(Grasp(x_b)).
    pub grasp: (usize, f64),
    /// Q(AskAttr(a)) per attribute of the model; `None` for attributes already asked.
    pub ask_attribute: [Option<f64>; crate::model::MAX_ATTRIBUTES],
    /// x_b and Q(AskPoint(x_b)).
    pub ask_point: (usize, f64),
}

impl AttrPomdp {
    /// The planner with the configured rewards and depth.
    pub fn new(config: &PlannerConfig) -> Self {
        Self {
            rewards: Rewards::from_config(config),
            depth: config.depth,
        }
    }

    /// The same planner searching `depth` questions deep.
    pub fn with_depth(self, depth: u32) -> Self {
        Self { depth, ..self }
    }

    /// Search depth.
    pub fn depth(&self) -> u32 {
        self.depth
    }

    /// Root Q-values at `belief`, with the attributes in the bit mask `used` already asked.
    pub fn q_values(&self, model: &ObservationModel, belief: &Belief, used: u32) -> AttrQValues {
        let beta = belief.as_array();
        let (xb, max) = argmax(belief.probabilities());
        let mut ask_attribute = [None; crate::model::MAX_ATTRIBUTES];
        if self.depth > 0 {
            for (a, q) in ask_attribute
                .iter_mut()
                .enumerate()
                .take(model.n_attributes)
            {
                if used & (1 << a) == 0 {
                    *q = Some(self.ask_attribute(model, beta, 1.0, self.depth, used, a));
                }
            }
        }
        let point = if self.depth > 0 {
            self.ask_point(model, beta, 1.0, self.depth, used, xb)
        } else {
            f64::NEG_INFINITY
        };
        AttrQValues {
            grasp: (xb, self.rewards.grasp_value(max, 1.0)),
            ask_attribute,
            ask_point: (xb, point),
        }
    }

    /// The best action; ties go to Grasp, then the attributes in model order, then AskPoint.
    pub fn decide(&self, model: &ObservationModel, belief: &Belief, used: u32) -> Action {
        let q = self.q_values(model, belief, used);
        let mut best = Best::new();
        best.offer(Action::Grasp(q.grasp.0), q.grasp.1);
        for (a, value) in q.ask_attribute.iter().enumerate() {
            if let Some(v) = value {
                best.offer(Action::AskAttribute(a), *v);
            }
        }
        best.offer(Action::AskPoint(q.ask_point.0), q.ask_point.1);
        best.choice.map_or(Action::Grasp(q.grasp.0), |(a, _)| a)
    }

    /// `mass * V(beta / mass, depth)`.
    fn value(&self, m: &ObservationModel, beta: &Beta, mass: f64, depth: u32, used: u32) -> f64 {
        let (xb, max) = argmax(&beta[..m.n]);
        let mut best = self.rewards.grasp_value(max, mass);
        if depth == 0 {
            return best;
        }
        for a in 0..m.n_attributes {
            if used & (1 << a) == 0 {
                best = best.max(self.ask_attribute(m, beta, mass, depth, used, a));
            }
        }
        best.max(self.ask_point(m, beta, mass, depth, used, xb))
    }

    fn ask_attribute(
        &self,
        m: &ObservationModel,
        beta: &Beta,
        mass: f64,
        depth: u32,
        used: u32,
        a: usize,
    ) -> f64 {
        let table = &m.attributes[a];
        let used = used | (1 << a);
        let mut child = [0.0; shm_types::MAX_OBJECTS];
        let mut q = self.rewards.ask_attribute * mass;
        for o in 0..table.m {
            let l = &table.likelihood[o];
            let child_mass = weigh(beta, m.n, |x| l[x], &mut child);
            q += branch(beta, mass, &child, child_mass, |b, z| {
                self.value(m, b, z, depth - 1, used)
            });
        }
        q
    }

    fn ask_point(
        &self,
        m: &ObservationModel,
        beta: &Beta,
        mass: f64,
        depth: u32,
        used: u32,
        xb: usize,
    ) -> f64 {
        let yes = m.point_yes;
        let mut child = [0.0; shm_types::MAX_OBJECTS];
        let mut q = self.rewards.ask_point * mass;
        for said_yes in [true, false] {
            let child_mass = weigh(
                beta,
                m.n,
                |x| {
                    if (x == xb) == said_yes {
                        yes
                    } else {
                        1.0 - yes
                    }
                },
                &mut child,
            );
            q += branch(beta, mass, &child, child_mass, |b, z| {
                self.value(m, b, z, depth - 1, used)
            });
        }
        q
    }
}
