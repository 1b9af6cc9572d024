//! Tie-breaking, the action space of every method, and the baselines' rules.

use igrasp_config::{Config, PlannerConfig};
use planner_proc::model::{Action, Answer, AttributeTable, ObservationModel};
use planner_proc::policy::{History, Policy, RandAsk, Reg};
use planner_proc::{AttrPomdp, Belief, ObjectPomdp, ObjectQuestions};
use std::collections::HashSet;

fn planner_config() -> PlannerConfig {
    Config::defaults().unwrap().planner
}

/// `n` objects whose attribute `a` row is one-hot at `values[a][x]` (m values each).
fn model(values: &[Vec<usize>], m: usize, eps: f64) -> ObservationModel {
    let n = values[0].len();
    let tables: Vec<AttributeTable> = values
        .iter()
        .map(|vals| {
            let mut t = AttributeTable::new(m);
            for (x, &v) in vals.iter().enumerate() {
                let mut row = vec![0.0; m];
                row[v] = 1.0;
                t.set_row(x, &row, eps);
            }
            t
        })
        .collect();
    ObservationModel::new(n, &tables, 0.99, Some((0, 1)))
}

#[test]
fn a_certain_belief_grasps() {
    let m = model(&[vec![0, 1, 2], vec![0, 1, 2]], 3, 0.02);
    let b = Belief::from_scores(&[0.0, 1.0, 0.0]);
    assert_eq!(
        AttrPomdp::new(&planner_config()).decide(&m, &b, 0),
        Action::Grasp(1)
    );
}

#[test]
fn equal_attributes_tie_to_the_first_in_the_list() {
    // Both attributes split the objects identically: their Q-values are equal.
    let m = model(&[vec![0, 0, 1, 1], vec![0, 0, 1, 1]], 2, 0.0);
    let b = Belief::from_scores(&[1.0; 4]);
    let planner = AttrPomdp::new(&planner_config());
    let q = planner.q_values(&m, &b, 0);
    assert!((q.ask_attribute[0].unwrap() - q.ask_attribute[1].unwrap()).abs() < 1e-12);
    assert_eq!(planner.decide(&m, &b, 0), Action::AskAttribute(0));
    // With the first already asked, the second is chosen.
    assert_eq!(planner.decide(&m, &b, 0b01), Action::AskAttribute(1));
}

#[test]
fn an_attribute_ties_ahead_of_pointing_and_grasp_ahead_of_both() {
    // Two objects, a perfect attribute and perfect pointing at equal cost: equal Q-values.
    let mut config = planner_config();
    config.ask_point_reward = config.ask_attribute_reward;
    config.point_yes_probability = 1.0;
    let mut m = model(&[vec![0, 1], vec![0, 0]], 2, 0.0);
    m.point_yes = 1.0;
    let b = Belief::from_scores(&[1.0, 1.0]);
    let planner = AttrPomdp::new(&config).with_depth(1);
    let q = planner.q_values(&m, &b, 0);
    assert!(
        (q.ask_attribute[0].unwrap() - q.ask_point.1).abs() < 1e-12,
        "{q:?}"
    );
    assert_eq!(planner.decide(&m, &b, 0), Action::AskAttribute(0));
    // Asking for free at a certain belief gains nothing: Grasp wins the tie.
    config.ask_attribute_reward = 0.0;
    config.ask_point_reward = 0.0;
    let certain = Belief::from_scores(&[1.0, 0.0]);
    let free = AttrPomdp::new(&config);
    let q = free.q_values(&m, &certain, 0);
    assert!(
        (q.grasp.1 - q.ask_attribute[0].unwrap()).abs() < 1e-12,
        "{q:?}"
    );
    assert_eq!(free.decide(&m, &certain, 0), Action::Grasp(0));
}

#[test]
fn attr_pomdp_acts_on_the_most_likely_object_only() {
    let m = model(&[vec![0, 1, 2, 3], vec![3, 2, 1, 0]], 4, 0.02);
    let b = Belief::from_scores(&[0.1, 0.2, 0.4, 0.3]);
    let q = AttrPomdp::new(&planner_config()).q_values(&m, &b, 0);
    assert_eq!((q.grasp.0, q.ask_point.0), (2, 2));
    assert!(
        q.ask_attribute[..2].iter().all(Option::is_some)
            && q.ask_attribute[2..].iter().all(Option::is_none)
    );
}

#[test]
fn fetch_points_at_or_grasps_any_object_and_ingress_also_describes() {
    let m = model(&[vec![0, 1, 2, 1, 0], vec![0, 0, 1, 1, 2]], 3, 0.02);
    let b = Belief::from_scores(&[0.3, 0.1, 0.2, 0.25, 0.15]);
    let config = planner_config();
    let fetch: HashSet<Action> = ObjectPomdp::new(&config, ObjectQuestions::Point)
        .q_values(&m, &b)
        .into_iter()
        .map(|(a, _)| a)
        .collect();
    let expected: HashSet<Action> = (0..5)
        .flat_map(|i| [Action::Grasp(i), Action::AskPoint(i)])
        .collect();
    assert_eq!(fetch, expected);
    let ingress: HashSet<Action> = ObjectPomdp::new(&config, ObjectQuestions::PointAndDescribe)
        .q_values(&m, &b)
        .into_iter()
        .map(|(a, _)| a)
        .collect();
    let expected: HashSet<Action> = (0..5)
        .flat_map(|i| [Action::Grasp(i), Action::AskPoint(i), Action::Describe(i)])
        .collect();
    assert_eq!(ingress, expected);
}

#[test]
fn fetch_q_of_grasping_object_i_is_its_expected_reward() {
    let m = model(&[vec![0, 1, 2], vec![0, 1, 2]], 3, 0.02);
    let b = Belief::from_scores(&[0.5, 0.3, 0.2]);
    let q = ObjectPomdp::new(&planner_config(), ObjectQuestions::Point).q_values(&m, &b);
    for (i, p) in [0.5, 0.3, 0.2].iter().enumerate() {
        let (_, value) = q.iter().find(|(a, _)| *a == Action::Grasp(i)).unwrap();
        assert!((value - (2.0 * p - 1.0)).abs() < 1e-12);
    }
}

#[test]
fn describe_likelihood_follows_the_attribute_rows() {
    let m = model(&[vec![0, 1, 0], vec![2, 2, 1]], 3, 0.0);
    // Object 0 is described as (colour 0, location 2): object 2 shares the colour, not the place.
    assert!((m.describe_yes[0][0] - 0.99).abs() < 1e-12);
    assert!((m.describe_yes[0][1] - 0.01).abs() < 1e-12);
    assert!((m.describe_yes[0][2] - 0.01).abs() < 1e-12);
}

#[test]
fn randask_asks_only_attr_pomdp_questions_until_confident() {
    let m = model(&[vec![0, 1, 2, 3], vec![0, 1, 2, 3]], 4, 0.02);
    let b = Belief::from_scores(&[0.4, 0.3, 0.2, 0.1]);
    let mut seen = HashSet::new();
    for seed in 0..200 {
        let mut r = RandAsk::new(&planner_config(), seed);
        let a = r.decide(
            &m,
            &b,
            &History {
                questions: 0,
                used_attributes: 0b10,
            },
        );
        assert!(
            matches!(a, Action::AskAttribute(0) | Action::AskPoint(0)),
            "{a:?}"
        );
        seen.insert(a);
    }
    assert_eq!(seen.len(), 2, "both available questions are drawn");
    let confident = Belief::from_scores(&[0.95, 0.05, 0.0, 0.0]);
    assert_eq!(
        RandAsk::new(&planner_config(), 1).decide(&m, &confident, &History::default()),
        Action::Grasp(0)
    );
}

#[test]
fn reg_describes_the_best_remaining_object_and_grasps_on_yes() {
    let m = model(&[vec![0, 1, 2], vec![0, 1, 2]], 3, 0.02);
    let mut b = Belief::from_scores(&[0.5, 0.3, 0.2]);
    let mut reg = Reg::default();
    let h = History::default();
    assert_eq!(reg.decide(&m, &b, &h), Action::Describe(0));
    reg.observe(&m, &mut b, Action::Describe(0), Answer::No);
    assert_eq!(b.probabilities()[0], 0.0);
    assert_eq!(reg.decide(&m, &b, &h), Action::Describe(1));
    reg.observe(&m, &mut b, Action::Describe(1), Answer::Yes);
    assert_eq!(reg.decide(&m, &b, &h), Action::Grasp(1));
    reg.reset();
    assert_eq!(
        reg.decide(&m, &Belief::from_scores(&[0.5, 0.3, 0.2]), &h),
        Action::Describe(0)
    );
}
