//! A planner decision allocates nothing after start-up, for every method (counts, not times).

use igrasp_config::Config;
use igrasp_tests::counting_allocator::{CountingAllocator, allocations};
use planner_proc::PreparedEpisode;
use planner_proc::generator::{Ambiguity, GeneratorConfig, generate};
use planner_proc::model::{Action, Answer};
use planner_proc::policy::{History, Method};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn decisions_and_belief_updates_allocate_nothing() {
    let config = Config::defaults().unwrap();
    let episodes: Vec<PreparedEpisode> = generate(&GeneratorConfig {
        episodes: 5,
        objects: (32, 32),
        ambiguity: Ambiguity::Category,
        seed: 4,
    })
    .iter()
    .map(|e| PreparedEpisode::new(e, &config.planner).unwrap())
    .collect();
    for method in [
        Method::Attr,
        Method::Fetch,
        Method::Ingress,
        Method::Randask,
        Method::Reg,
    ] {
        let mut config = config.planner.clone();
        if matches!(method, Method::Ingress | Method::Fetch) {
            config.depth = 2; // O(n^d): keep the test quick at n = 32
        }
        let mut policy = method.policy(&config, 1);
        for e in &episodes {
            let mut belief = e.initial_belief;
            let mut history = History::default();
            let before = allocations();
            for _ in 0..4 {
                let action = policy.decide(&e.model, &belief, &history);
                let answer = match action {
                    Action::AskAttribute(a) => Answer::Value(e.truth[a]),
                    _ => Answer::No,
                };
                if action.is_question() {
                    policy.observe(&e.model, &mut belief, action, answer);
                    history.questions += 1;
                    if let Action::AskAttribute(a) = action {
                        history.used_attributes |= 1 << a;
                    }
                }
            }
            assert_eq!(allocations() - before, 0, "{method:?}");
            policy.reset();
        }
    }
}
