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

#[test]
fn parsing_an_answer_allocates_nothing() {
    use planner_proc::answer_parser::{Expected, parse_answer};
    let answers = [
        "yes that's it",
        "not that one",
        "it's the reddish one on the top left",
        "the one next to the bowl",
        "",
        "I don't know",
    ];
    let before = allocations();
    for text in answers {
        for expected in [Expected::YesNo, Expected::Colour, Expected::Location] {
            std::hint::black_box(parse_answer(std::hint::black_box(text), expected));
        }
    }
    assert_eq!(allocations() - before, 0);
}

#[test]
fn a_dialogue_turn_allocates_nothing_once_the_dialogue_has_started() {
    use planner_proc::Dialogue;
    use shm_types::{
        DialogueAnswer, GroundingResult, MotionState, MotionStatus, ObjectGrounding, Text,
    };
    let config = Config::defaults().unwrap();
    let mut g = GroundingResult {
        query_id: 2,
        image_size_px: [640, 480],
        ..Default::default()
    };
    for k in 0..10 {
        let mut o = ObjectGrounding {
            id: k,
            centre_px: [60.0 * k as f64 + 20.0, 100.0 + 30.0 * (k % 3) as f64],
            centroid_in_base_m: [0.5, -0.3 + 0.06 * k as f64, 0.04],
            grasp_status: shm_types::GraspStatus::Graspable as u32,
            target_score: 0.1,
            ..Default::default()
        };
        o.color_prob[(k % 4) as usize] = 1.0;
        g.push(o);
    }
    let mut dialogue = Dialogue::new(&config.planner).unwrap();
    let mut step = dialogue.on_grounding(&g, 0);
    let before = allocations();
    let mut now = 0;
    for _ in 0..20 {
        now += 1_000_000;
        if let Some(m) = step.motion {
            let done = MotionStatus {
                request_id: m.request_id,
                state: MotionState::Done as u8,
                ..Default::default()
            };
            step = dialogue.on_motion_status(&done, now);
            if !dialogue.is_running() {
                break;
            }
        }
        let _ = dialogue.on_tick(now);
        let _ = dialogue.on_grounding(&g, now);
        if let Some(q) = step.question {
            let answer = DialogueAnswer {
                query_id: q.query_id,
                question_id: q.question_id,
                text: Text::new("no, it's the blue one at the top left"),
                ..Default::default()
            };
            step = dialogue.on_answer(&answer, now);
        }
    }
    assert_eq!(allocations() - before, 0);
}
