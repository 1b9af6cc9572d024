//! The disambiguation model shared by Attr-POMDP and the baselines: actions, answers, rewards,
//! and the per-episode observation tables built from the grounding of each object.
//!
//! Conventions (paper section "Attribute-Guided Disambiguation"):
//! - attribute row of object x for attribute alpha: a distribution over alpha's values;
//!   colour = the 10 colour probabilities normalised (uniform if they sum to 0), location =
//!   softmax(-lambda d) over the 3x3 image grid;
//! - p(o | x, AskAttr(alpha)) = (1 - eps) A_alpha[x, o] + eps / m;
//! - p(yes | x = pointed) = point_yes, p(yes | x != pointed) = 1 - point_yes.

use igrasp_config::PlannerConfig;
use shm_types::MAX_OBJECTS;

/// Most attribute concepts a model holds (colour and location today; size and shape fit).
pub const MAX_ATTRIBUTES: usize = 4;
/// Most values one attribute may have.
pub const MAX_VALUES: usize = shm_types::vocabulary::MAX_ATTRIBUTE_VALUES;

/// Something the robot can do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Action {
    /// Grasp object `i`; ends the episode.
    Grasp(usize),
    /// "What is the <attribute> of your target?" (attribute index into the model's list).
    AskAttribute(usize),
    /// "Do you mean this one?" while pointing at object `i`.
    AskPoint(usize),
    /// "Is it the <top colour of i> one at the <top location of i>?" (INGRESS, REG).
    Describe(usize),
}

impl Action {
    /// Whether the action is a question.
    pub fn is_question(self) -> bool {
        !matches!(self, Action::Grasp(_))
    }
}

/// What the user said.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Answer {
    /// A value index of the asked attribute.
    Value(usize),
    /// Yes.
    Yes,
    /// No.
    No,
}

/// Rewards and noise: [`PlannerConfig`] in the units the search uses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rewards {
    /// Reward of an attribute question.
    pub ask_attribute: f64,
    /// Reward of a pointing question.
    pub ask_point: f64,
    /// Reward of a describe question (INGRESS, REG); the paper prices it like an attribute one.
    pub describe: f64,
    /// Reward of grasping the target.
    pub grasp_correct: f64,
    /// Reward of grasping another object.
    pub grasp_wrong: f64,
}

impl Rewards {
    /// From the planner configuration.
    pub fn from_config(c: &PlannerConfig) -> Self {
        Self {
            ask_attribute: c.ask_attribute_reward,
            ask_point: c.ask_point_reward,
            describe: c.ask_attribute_reward,
            grasp_correct: c.grasp_correct_reward,
            grasp_wrong: c.grasp_wrong_reward,
        }
    }

    /// Expected grasp reward of an (unnormalised) belief of total `mass` whose best object has
    /// weight `max`: `R_c max + R_w (mass - max)`, i.e. `2 max(b) - 1` for a normalised belief.
    #[inline]
    pub fn grasp_value(&self, max: f64, mass: f64) -> f64 {
        self.grasp_correct * max + self.grasp_wrong * (mass - max)
    }
}

/// One attribute's observation table for the objects of an episode.
#[derive(Debug, Clone, Copy)]
pub struct AttributeTable {
    /// Number of values m.
    pub m: usize,
    /// `row[x][o]`: A[x, o], the attribute row of object x (sums to 1).
    pub row: [[f64; MAX_VALUES]; MAX_OBJECTS],
    /// `likelihood[o][x]` = (1 - eps) A[x, o] + eps / m: laid out by answer so an update is a
    /// contiguous product.
    pub likelihood: [[f64; MAX_OBJECTS]; MAX_VALUES],
}

impl AttributeTable {
    /// An empty table for an attribute with `m` values.
    pub fn new(m: usize) -> Self {
        Self {
            m,
            row: [[0.0; MAX_VALUES]; MAX_OBJECTS],
            likelihood: [[0.0; MAX_OBJECTS]; MAX_VALUES],
        }
    }

    /// Sets object `x`'s row from raw non-negative weights (normalised; uniform if they sum to
    /// 0) and its likelihood column with noise `eps`.
    pub fn set_row(&mut self, x: usize, weights: &[f64], eps: f64) {
        let sum: f64 = weights.iter().sum();
        let m = self.m;
        for o in 0..m {
            let a = if sum > 0.0 {
                weights[o] / sum
            } else {
                1.0 / m as f64
            };
            self.row[x][o] = a;
            self.likelihood[o][x] = (1.0 - eps) * a + eps / m as f64;
        }
    }

    /// The most likely value of object `x` (lowest index on ties).
    pub fn top_value(&self, x: usize) -> usize {
        argmax(&self.row[x][..self.m]).0
    }
}

/// Everything the planners know about one episode's objects.
#[derive(Debug, Clone)]
pub struct ObservationModel {
    /// Number of objects.
    pub n: usize,
    /// Attribute tables, in the order of the model's attribute list.
    pub attributes: [AttributeTable; MAX_ATTRIBUTES],
    /// Number of attribute tables in use.
    pub n_attributes: usize,
    /// p(yes | x is the pointed object).
    pub point_yes: f64,
    /// `describe_yes[i][x]`: p(yes | x, Describe(i)) = 0.01 + 0.98 P(colour_x = c_i) P(location_x = l_i).
    pub describe_yes: [[f64; MAX_OBJECTS]; MAX_OBJECTS],
}

impl ObservationModel {
    /// A model for `n` objects with the attribute tables `tables` (at most
    /// [`MAX_ATTRIBUTES`]), pointing reliability `point_yes`, and, for describe questions, the
    /// indices of the colour and location tables.
    pub fn new(
        n: usize,
        tables: &[AttributeTable],
        point_yes: f64,
        colour_location: Option<(usize, usize)>,
    ) -> Self {
        let mut attributes = [AttributeTable::new(1); MAX_ATTRIBUTES];
        let n_attributes = tables.len().min(MAX_ATTRIBUTES);
        attributes[..n_attributes].copy_from_slice(&tables[..n_attributes]);
        let mut model = Self {
            n,
            attributes,
            n_attributes,
            point_yes,
            describe_yes: [[0.0; MAX_OBJECTS]; MAX_OBJECTS],
        };
        if let Some((c, l)) =
            colour_location.filter(|(c, l)| *c < n_attributes && *l < n_attributes)
        {
            let (colour, location) = (&tables[c], &tables[l]);
            for i in 0..n {
                let (c, l) = (colour.top_value(i), location.top_value(i));
                for x in 0..n {
                    model.describe_yes[i][x] = 0.01 + 0.98 * colour.row[x][c] * location.row[x][l];
                }
            }
        }
        model
    }

    /// The attribute tables in use.
    pub fn tables(&self) -> &[AttributeTable] {
        &self.attributes[..self.n_attributes]
    }
}

/// Index and value of the largest element (lowest index on ties; (0, -inf) when empty).
#[inline]
pub fn argmax(values: &[f64]) -> (usize, f64) {
    let mut best = (0, f64::NEG_INFINITY);
    for (i, &v) in values.iter().enumerate() {
        if v > best.1 {
            best = (i, v);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_are_normalised_and_likelihoods_mix_in_noise() {
        let mut t = AttributeTable::new(4);
        t.set_row(0, &[2.0, 1.0, 1.0, 0.0], 0.2);
        assert_eq!(&t.row[0][..4], &[0.5, 0.25, 0.25, 0.0]);
        assert!((t.likelihood[0][0] - (0.8 * 0.5 + 0.05)).abs() < 1e-15);
        assert!((t.likelihood[3][0] - 0.05).abs() < 1e-15);
        t.set_row(1, &[0.0; 4], 0.2);
        assert_eq!(&t.row[1][..4], &[0.25; 4]);
        let column: f64 = (0..4).map(|o| t.likelihood[o][1]).sum();
        assert!((column - 1.0).abs() < 1e-15);
    }

    #[test]
    fn argmax_prefers_the_lowest_index() {
        assert_eq!(argmax(&[0.2, 0.5, 0.5]), (1, 0.5));
        assert_eq!(argmax(&[]).0, 0);
    }

    #[test]
    fn grasp_value_is_two_max_minus_one_when_normalised() {
        let r = Rewards::from_config(&igrasp_config::Config::defaults().unwrap().planner);
        assert!((r.grasp_value(0.7, 1.0) - 0.4).abs() < 1e-15);
    }
}
