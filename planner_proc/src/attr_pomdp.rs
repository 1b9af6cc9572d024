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
use crate::search::{Best, Beta, branch_value, mass_and_max, weigh_argmax};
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
        let (xb, max) = argmax(belief.probabilities());
        let root = Node {
            beta: belief.as_array(),
            mass: 1.0,
            xb,
            max,
        };
        let mut ask_attribute = [None; crate::model::MAX_ATTRIBUTES];
        if self.depth > 0 {
            for (a, q) in ask_attribute
                .iter_mut()
                .enumerate()
                .take(model.n_attributes)
            {
                if used & (1 << a) == 0 {
                    *q = Some(self.ask_attribute(model, &root, self.depth, used, a));
                }
            }
        }
        let point = if self.depth > 0 {
            self.ask_point(model, &root, self.depth, used)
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
    ///
    /// Only the largest value matters here, so a question is not searched when even perfect
    /// knowledge after it (grasping right with all the mass) could not beat the best value
    /// found: the result is exactly the full search's. The root ([`Self::q_values`]) searches
    /// every question, as its Q-values are reported.
    fn value(&self, m: &ObservationModel, node: &Node<'_>, depth: u32, used: u32) -> f64 {
        let mut best = self.rewards.grasp_value(node.max, node.mass);
        if depth == 0 {
            return best;
        }
        let r = &self.rewards;
        let ceiling = |ask: f64| (ask + r.grasp_correct.max(r.grasp_wrong)) * node.mass;
        for a in 0..m.n_attributes {
            if used & (1 << a) == 0 && ceiling(r.ask_attribute) > best {
                best = best.max(self.ask_attribute(m, node, depth, used, a));
            }
        }
        if ceiling(r.ask_point) > best {
            best = best.max(self.ask_point(m, node, depth, used));
        }
        best
    }

    fn ask_attribute(
        &self,
        m: &ObservationModel,
        node: &Node<'_>,
        depth: u32,
        used: u32,
        a: usize,
    ) -> f64 {
        let table = &m.attributes[a];
        let q = self.rewards.ask_attribute * node.mass;
        let answers = (0..table.m).map(|o| &table.likelihood[o]);
        q + self.answers(
            m,
            node,
            depth,
            used | (1 << a),
            answers.map(|l| move |x: usize| l[x]),
        )
    }

    fn ask_point(&self, m: &ObservationModel, node: &Node<'_>, depth: u32, used: u32) -> f64 {
        let (yes, xb) = (m.point_yes, node.xb);
        let w = move |said_yes: bool| {
            move |x: usize| {
                if (x == xb) == said_yes {
                    yes
                } else {
                    1.0 - yes
                }
            }
        };
        let q = self.rewards.ask_point * node.mass;
        q + self.answers(m, node, depth, used, [w(true), w(false)].into_iter())
    }

    /// `sum_o p(o | b, a) V(b'_o, depth - 1)` over the answers whose likelihoods are `answers`.
    fn answers<W: Fn(usize) -> f64>(
        &self,
        m: &ObservationModel,
        node: &Node<'_>,
        depth: u32,
        used: u32,
        answers: impl Iterator<Item = W>,
    ) -> f64 {
        let mut q = 0.0;
        if depth == 1 {
            // The children are leaves, most of the tree: their values need only their mass and
            // largest entry, no stored belief.
            let parent_leaf = self.rewards.grasp_value(node.max, node.mass);
            for w in answers {
                let (z, top) = mass_and_max(node.beta, m.n, w);
                q += branch_value(
                    node.mass,
                    z,
                    || parent_leaf,
                    || self.rewards.grasp_value(top, z),
                );
            }
            return q;
        }
        let mut child = [0.0; shm_types::MAX_OBJECTS];
        for w in answers {
            let (mass, xb, max) = weigh_argmax(node.beta, m.n, w, &mut child);
            let child = Node {
                beta: &child,
                mass,
                xb,
                max,
            };
            q += branch_value(
                node.mass,
                mass,
                || self.value(m, node, depth - 1, used),
                || self.value(m, &child, depth - 1, used),
            );
        }
        q
    }
}

/// A belief of the search: unnormalised entries, their mass, and the largest entry x_b.
struct Node<'a> {
    beta: &'a Beta,
    mass: f64,
    xb: usize,
    max: f64,
}
