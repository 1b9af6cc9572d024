//! The live dialogue on the default synthetic scene and on hand-made groundings: rendered,
//! perceived and grounded for the user's query, asked about by each method and answered in
//! words by the simulated user; re-asking, re-grounding, failed grasps and giving up.

use igrasp_config::Config;
use perception_proc::Perception;
use planner_proc::answer_parser::{Expected, ParsedAnswer, parse_answer};
use planner_proc::{Dialogue, DialogueStep, Method};
use shm_types::{
    Attribute, DialogueAnswer, DialogueEventKind, DialogueQuestion, FailureReason, FrameView,
    GroundingResult, MotionKind, MotionState, MotionStatus, ObjectGrounding, PinholeCamera,
    QuestionKind, Text, vocabulary,
};
use sim::{Scene, SimulatedUser, TargetTruth};

const SECOND: u64 = 1_000_000_000;

fn grounded_scene(config: &Config, scene: &Scene) -> GroundingResult {
    let header = sim::frame_header(&config.camera);
    let mut payload = vec![0; header.payload_len()];
    sim::render(scene, &header, &mut payload);
    let frame = FrameView::new(&header, &payload).unwrap();
    let mut g = GroundingResult {
        query_id: 1,
        ..Default::default()
    };
    Perception::from_config(config)
        .unwrap()
        .process(&frame, &scene.query, &mut g)
        .unwrap();
    g
}

fn target_index(g: &GroundingResult, scene: &Scene) -> usize {
    let t = scene.target_object().centre();
    let d = |c: [f64; 3]| (c[0] - f64::from(t.x)).hypot(c[1] - f64::from(t.y));
    (0..g.objects().len())
        .min_by(|&a, &b| {
            d(g.objects[a].centroid_in_base_m).total_cmp(&d(g.objects[b].centroid_in_base_m))
        })
        .unwrap()
}

fn user_for(config: &Config, scene: &Scene, seed: u64) -> SimulatedUser {
    let camera = PinholeCamera::of(&sim::frame_header(&config.camera));
    let [u, v] = camera
        .project(scene.target_object().centre().as_dvec3().to_array())
        .unwrap();
    let location = vocabulary::location_cell(
        u / f64::from(config.camera.width_px),
        v / f64::from(config.camera.height_px),
    );
    SimulatedUser::new(
        TargetTruth::new(scene.target_object().color_index(), location),
        1.0,
        seed,
    )
}

fn done(request_id: u64) -> MotionStatus {
    MotionStatus {
        request_id,
        state: MotionState::Done as u8,
        ..Default::default()
    }
}

/// A dialogue with the user until it decides to grasp: the pointing motions finish at once.
/// Returns the grasping step and every question asked.
fn converse(
    dialogue: &mut Dialogue,
    mut step: DialogueStep,
    user: &mut SimulatedUser,
    target: usize,
) -> (DialogueStep, Vec<DialogueQuestion>) {
    let mut asked = Vec::new();
    let mut now = 0;
    while step.grasping.is_none() && step.declined.is_none() {
        now += SECOND;
        if let Some(point) = step.motion {
            // Pointing first; the question comes once the arm reports that it points.
            assert_eq!(point.kind, MotionKind::PointAt as u8);
            assert!(step.question.is_none(), "asked before pointing");
            step = dialogue.on_motion_status(&done(point.request_id), now);
        }
        let question = step.question.expect("a question until the grasp");
        asked.push(question);
        let answer = user.answer(&question, Some(target));
        step = dialogue.on_answer(&answer, now);
        assert!(asked.len() <= 12, "{:?}", texts(&asked));
    }
    (step, asked)
}

fn texts(asked: &[DialogueQuestion]) -> Vec<String> {
    asked.iter().map(|q| q.text.as_str().to_owned()).collect()
}

#[test]
fn asks_then_grasps_the_green_apple() {
    let config = Config::defaults().unwrap();
    let scene = Scene::default_scene().unwrap();
    let g = grounded_scene(&config, &scene);
    let target = target_index(&g, &scene);
    let mut user = user_for(&config, &scene, 7);
    let mut dialogue = Dialogue::new(&config.planner).unwrap();
    let first = dialogue.on_grounding(&g, 0);
    assert_eq!(first.events[0].kind(), Ok(DialogueEventKind::Started));
    let (step, asked) = converse(&mut dialogue, first, &mut user, target);
    let (grasped, questions) = step.grasping.unwrap();
    assert_eq!(grasped, target, "asked {:?}", texts(&asked));
    assert!(questions >= 1, "two apples: the robot must ask");
    let grasp = step.motion.unwrap();
    assert_eq!(
        (grasp.kind, grasp.object_id),
        (MotionKind::Grasp as u8, g.objects[target].id)
    );
    assert!(asked[0].text.as_str().starts_with("what is the"));
    // "give me the apple" leaves only the apples: the colour question offers their colours.
    let mut offered: Vec<_> = asked[0]
        .offered()
        .iter()
        .map(|v| shm_types::COLORS[usize::from(*v)])
        .collect();
    offered.sort_unstable();
    assert_eq!(offered, vec!["green", "red"], "{:?}", texts(&asked));
    assert!(
        ["red or green?", "green or red?"]
            .iter()
            .any(|end| asked[0].text.as_str().ends_with(end)),
        "{:?}",
        texts(&asked)
    );
    // The grasp done ends the dialogue; the same query does not start again.
    let end = dialogue.on_motion_status(&done(grasp.request_id), 100 * SECOND);
    assert_eq!(end.events[0].kind(), Ok(DialogueEventKind::Grasped));
    assert!(!dialogue.is_running());
    assert!(dialogue.on_grounding(&g, 101 * SECOND).is_empty());
}

#[test]
fn every_method_finds_the_green_apple_through_the_live_dialogue() {
    let config = Config::defaults().unwrap();
    let scene = Scene::default_scene().unwrap();
    let g = grounded_scene(&config, &scene);
    let target = target_index(&g, &scene);
    for method in [
        Method::Attr,
        Method::Fetch,
        Method::Ingress,
        Method::Randask,
        Method::Reg,
    ] {
        let mut user = user_for(&config, &scene, 3);
        let mut dialogue = Dialogue::with_method(&config.planner, method, 5).unwrap();
        let first = dialogue.on_grounding(&g, 0);
        let (step, asked) = converse(&mut dialogue, first, &mut user, target);
        assert_eq!(
            step.grasping.map(|(i, _)| i),
            Some(target),
            "{method:?} asked {:?}",
            texts(&asked)
        );
        let kinds: Vec<_> = asked.iter().map(|q| q.kind().unwrap()).collect();
        match method {
            Method::Fetch => assert!(kinds.iter().all(|k| *k == QuestionKind::AskPoint)),
            Method::Reg => assert!(kinds.iter().all(|k| *k == QuestionKind::AskDescribe)),
            Method::Ingress => assert!(
                kinds
                    .iter()
                    .all(|k| matches!(k, QuestionKind::AskPoint | QuestionKind::AskDescribe))
            ),
            _ => {}
        }
        if let Some(q) = asked
            .iter()
            .find(|q| q.kind() == Ok(QuestionKind::AskDescribe))
        {
            assert!(
                q.text.as_str().starts_with("is it the ") && q.text.as_str().ends_with('?'),
                "{}",
                q.text.as_str()
            );
        }
    }
}

/// Two candidates, red at the left and green at the right, equally likely.
fn two_candidates() -> GroundingResult {
    let mut g = GroundingResult {
        query_id: 5,
        image_size_px: [640, 480],
        ..Default::default()
    };
    for (k, (colour, u)) in [(2usize, 100.0), (4usize, 540.0)].into_iter().enumerate() {
        let mut o = ObjectGrounding {
            id: 10 + k as u64,
            centre_px: [u, 240.0],
            centroid_in_base_m: [0.5, -0.2 + 0.4 * k as f64, 0.04],
            grasp_status: shm_types::GraspStatus::Graspable as u32,
            grasp_width_m: 0.05,
            target_score: 0.5,
            ..Default::default()
        };
        o.color_prob[colour] = 1.0;
        g.push(o);
    }
    g
}

/// An Attr-POMDP dialogue on `g` with the defaults, and its first question.
fn asked(g: &GroundingResult) -> (Dialogue, DialogueQuestion) {
    let config = Config::defaults().unwrap();
    let mut dialogue = Dialogue::new(&config.planner).unwrap();
    let q = dialogue
        .on_grounding(g, 0)
        .question
        .expect("a first question");
    (dialogue, q)
}

fn said(text: &str, q: &DialogueQuestion) -> DialogueAnswer {
    DialogueAnswer {
        query_id: q.query_id,
        question_id: q.question_id,
        text: Text::new(text),
        ..Default::default()
    }
}

#[test]
fn an_answer_that_says_nothing_is_asked_again_once() {
    let (mut dialogue, q) = asked(&two_candidates());
    assert_eq!(q.attribute, Attribute::Color as u8);
    let again = dialogue.on_answer(&said("hmm, what?", &q), SECOND);
    let q2 = again.question.expect("asked again");
    assert_eq!(q2.question_id, q.question_id);
    assert!(q2.text.as_str().starts_with("Sorry, I didn't understand."));
    // Garbage for the wrong question is ignored.
    let stale = DialogueAnswer {
        question_id: 77,
        ..said("green", &q)
    };
    assert!(dialogue.on_answer(&stale, SECOND).is_empty());
    // Twice nothing: the turn is spent and the next one planned (colour is used up).
    let next = dialogue.on_answer(&said("uh... um", &q2), 2 * SECOND);
    assert!(next.question.is_some() || next.motion.is_some());
    assert_ne!(
        next.question.map(|q| q.attribute),
        Some(Attribute::Color as u8)
    );
}

#[test]
fn a_user_who_never_answers_is_asked_again_then_the_robot_goes_home() {
    let config = Config::defaults().unwrap();
    let timeout = (config.planner.answer_timeout_s * 1e9) as u64;
    let g = two_candidates();
    let (mut dialogue, q) = asked(&g);
    // Perception stays alive throughout.
    let mut now = 0;
    let mut alive = |d: &mut Dialogue, until: u64| {
        while now < until {
            now += SECOND / 2;
            assert!(d.on_grounding(&g, now).is_empty());
        }
    };
    alive(&mut dialogue, timeout - SECOND);
    assert!(dialogue.on_tick(timeout - SECOND).is_empty());
    alive(&mut dialogue, timeout + SECOND);
    let again = dialogue.on_tick(timeout + SECOND);
    let q2 = again.question.expect("asked again");
    assert_eq!(q2.question_id, q.question_id);
    assert!(q2.text.as_str().starts_with("Sorry, I didn't hear you."));
    alive(&mut dialogue, 2 * timeout + 2 * SECOND);
    let gave_up = dialogue.on_tick(2 * timeout + 2 * SECOND);
    assert_eq!(gave_up.events[0].kind(), Ok(DialogueEventKind::GaveUp));
    assert_eq!(gave_up.motion.unwrap().kind, MotionKind::GoHome as u8);
    assert!(
        gave_up
            .said
            .unwrap()
            .text
            .as_str()
            .contains("didn't hear an answer")
    );
    assert!(!dialogue.is_running());
}

#[test]
fn perception_going_quiet_mid_dialogue_sends_the_arm_home() {
    let config = Config::defaults().unwrap();
    let mut dialogue = Dialogue::new(&config.planner).unwrap();
    let g = two_candidates();
    dialogue.on_grounding(&g, 0);
    assert!(dialogue.on_tick(SECOND).is_empty());
    let quiet = (config.planner.perception_timeout_s * 1e9) as u64 + SECOND;
    let step = dialogue.on_tick(quiet);
    assert_eq!(step.events[0].kind(), Ok(DialogueEventKind::GaveUp));
    assert_eq!(step.motion.unwrap().kind, MotionKind::GoHome as u8);
    assert!(
        step.said
            .unwrap()
            .text
            .as_str()
            .contains("perception stopped")
    );
}

#[test]
fn a_new_description_is_grounded_again_and_fused_into_the_belief() {
    let g = two_candidates();
    let (mut dialogue, q) = asked(&g);
    let step = dialogue.on_answer(&said("the one next to the bowl", &q), SECOND);
    let query = step.reground.expect("grounded again");
    assert_eq!(
        (query.query_id, query.revision, query.text.as_str()),
        (5, 1, "the one next to the bowl")
    );
    assert_eq!(
        step.events.last().unwrap().kind(),
        Ok(DialogueEventKind::Regrounding)
    );
    // A frame's grounding of the old revision changes nothing.
    assert!(dialogue.on_grounding(&g, 2 * SECOND).is_empty());
    // Perception says the second object fits the description.
    let mut fresh = g;
    fresh.query_revision = 1;
    fresh.objects[0].target_score = 0.05;
    fresh.objects[1].target_score = 0.95;
    let step = dialogue.on_grounding(&fresh, 3 * SECOND);
    assert_eq!(step.events[0].kind(), Ok(DialogueEventKind::Regrounded));
    let b = step.events[0].belief();
    assert!(b[1] > 0.8 && b[0] < 0.2, "{b:?}");
    assert_eq!(step.events[0].questions, 1);
}

#[test]
fn an_object_out_of_reach_or_in_collision_is_said_and_the_other_one_is_grasped() {
    for (reason, words) in [
        (FailureReason::Unreachable, "I cannot reach it"),
        (FailureReason::Workspace, "I cannot reach it"),
        (FailureReason::Collision, "I would hit something on the way"),
    ] {
        let g = two_candidates();
        let (mut dialogue, q) = asked(&g);
        let step = dialogue.on_answer(&said("green", &q), SECOND);
        let (first, _) = step.grasping.expect("a grasp");
        let step =
            dialogue.on_motion_status(&failed(step.motion.unwrap().request_id, reason), 2 * SECOND);
        assert_eq!(step.events[0].kind(), Ok(DialogueEventKind::GraspFailed));
        let told = step.said.expect("the user is told").text;
        assert!(
            told.as_str().contains(words),
            "{reason:?}: {}",
            told.as_str()
        );
        // Refused for this object, it would be refused again: the other one is all that is left.
        let (next, _) = step.grasping.expect("the next object is grasped");
        assert_ne!(next, first, "{reason:?}");
        assert_eq!(step.motion.unwrap().kind, MotionKind::Grasp as u8);
        assert!(dialogue.is_running());
    }
}

#[test]
fn a_failed_grasp_is_said_and_the_dialogue_goes_on_until_it_gives_up() {
    let config = Config::defaults().unwrap();
    let g = two_candidates();
    let (mut dialogue, q) = asked(&g);
    let mut step = dialogue.on_answer(&said("green", &q), SECOND);
    let mut now = SECOND;
    for attempt in 1..=config.planner.max_grasp_attempts {
        let (object, _) = step.grasping.expect("a grasp");
        let grasp = step.motion.unwrap();
        let failed = MotionStatus {
            request_id: grasp.request_id,
            state: MotionState::Failed as u8,
            reason: FailureReason::GraspMissed as u8,
            detail: Text::new("fingers closed at 0.001 m"),
            ..Default::default()
        };
        now += SECOND;
        step = dialogue.on_motion_status(&failed, now);
        assert_eq!(step.events[0].kind(), Ok(DialogueEventKind::GraspFailed));
        assert_eq!(step.events[0].object(), Some(object));
        let words = step.said.unwrap().text;
        assert!(
            words
                .as_str()
                .starts_with("I couldn't pick it up: my fingers closed on nothing")
        );
        if attempt == config.planner.max_grasp_attempts {
            assert_eq!(step.events[1].kind(), Ok(DialogueEventKind::GaveUp));
            assert_eq!(step.motion.unwrap().kind, MotionKind::GoHome as u8);
            assert!(!dialogue.is_running());
            return;
        }
        // The dialogue goes on: another question or another grasp.
        assert!(dialogue.is_running());
        while step.grasping.is_none() {
            if let Some(point) = step.motion.filter(|m| m.kind == MotionKind::PointAt as u8) {
                step = dialogue.on_motion_status(&done(point.request_id), now);
            }
            let q = step.question.expect("asks on");
            step = dialogue.on_answer(&said("yes", &q), now);
        }
    }
}

#[test]
fn every_phrasing_of_the_simulated_user_parses_to_what_it_means() {
    for colour in 0..shm_types::COLORS.len() {
        for location in 0..shm_types::LOCATIONS.len() {
            let mut user = SimulatedUser::new(TargetTruth::new(colour, location), 1.0, 9);
            for _ in 0..30 {
                for (attribute, expected) in [
                    (Attribute::Color, Expected::Colour),
                    (Attribute::Location, Expected::Location),
                ] {
                    let q = DialogueQuestion {
                        kind: QuestionKind::AskAttribute as u8,
                        attribute: attribute as u8,
                        ..Default::default()
                    };
                    let a = user.answer(&q, None);
                    let parsed = parse_answer(a.text.as_str(), expected);
                    let heard = match (parsed, attribute) {
                        (
                            ParsedAnswer::Values {
                                colour: Some(c), ..
                            },
                            Attribute::Color,
                        ) => c,
                        (
                            ParsedAnswer::Values {
                                location: Some(l), ..
                            },
                            Attribute::Location,
                        ) => l,
                        _ => panic!("{:?} -> {parsed:?}", a.text.as_str()),
                    };
                    let truth = if attribute == Attribute::Color {
                        colour
                    } else {
                        location
                    };
                    assert_eq!(usize::from(heard), truth, "{:?}", a.text.as_str());
                }
                let point = DialogueQuestion {
                    kind: QuestionKind::AskPoint as u8,
                    pointed_object: 1,
                    ..Default::default()
                };
                for (target, want) in [(Some(1), ParsedAnswer::Yes), (Some(0), ParsedAnswer::No)] {
                    let a = user.answer(&point, target);
                    assert_eq!(
                        parse_answer(a.text.as_str(), Expected::YesNo),
                        want,
                        "{:?}",
                        a.text.as_str()
                    );
                }
            }
        }
    }
}

#[test]
fn offered_values_are_values_some_candidate_has() {
    let (_, q) = asked(&two_candidates());
    let mut offered = q.offered().to_vec();
    offered.sort_unstable();
    assert_eq!(offered, vec![2, 4], "{}", q.text.as_str());
}

#[test]
fn a_colour_vocabulary_off_the_wire_is_refused() {
    let mut config = Config::defaults().unwrap().planner;
    config.attributes[0].values.swap(0, 1);
    let e = Dialogue::new(&config).err().expect("refused");
    assert!(
        e.to_string()
            .starts_with("planner.attributes[0] (color): values must be"),
        "{e}"
    );
}

#[test]
fn an_object_the_gripper_cannot_take_is_pointed_at_never_grasped() {
    let config = Config::defaults().unwrap();
    let mut g = GroundingResult {
        query_id: 3,
        ..Default::default()
    };
    // One candidate with all the belief: a plate, wider than the gripper opens.
    let mut plate = ObjectGrounding {
        id: 7,
        centroid_in_base_m: [0.5, 0.1, 0.01],
        extent_m: [0.21, 0.2, 0.02],
        grasp_status: shm_types::GraspStatus::TooWide as u32,
        target_score: 1.0,
        ..Default::default()
    };
    plate.color_prob[0] = 0.9;
    plate.location_prob[4] = 1.0;
    g.push(plate);
    let mut dialogue = Dialogue::new(&config.planner).unwrap();
    let step = dialogue.on_grounding(&g, 0);
    assert!(step.grasping.is_none());
    assert_eq!(step.declined, Some((0, shm_types::GraspStatus::TooWide)));
    let say = step.question.unwrap();
    assert_eq!(say.kind, QuestionKind::Inform as u8);
    assert!(
        say.text.as_str().contains("wider than my gripper"),
        "{}",
        say.text.as_str()
    );
    let point = step.motion.unwrap();
    assert_eq!(
        (point.kind, point.object_id),
        (MotionKind::PointAt as u8, 7)
    );
    // The episode is over: the same query does not start again.
    assert!(dialogue.on_grounding(&g, SECOND).is_empty());
}

/// One candidate only, so every method grasps at once; FETCH's first act on two is to point.
fn pointing_dialogue() -> (Dialogue, DialogueStep, GroundingResult) {
    let config = Config::defaults().unwrap();
    let g = two_candidates();
    let mut dialogue = Dialogue::with_method(&config.planner, Method::Fetch, 1).unwrap();
    let step = dialogue.on_grounding(&g, 0);
    assert_eq!(step.motion.unwrap().kind, MotionKind::PointAt as u8);
    (dialogue, step, g)
}

fn failed(request_id: u64, reason: FailureReason) -> MotionStatus {
    MotionStatus {
        request_id,
        state: MotionState::Failed as u8,
        reason: reason as u8,
        ..Default::default()
    }
}

#[test]
fn a_pointing_that_fails_is_asked_in_words_and_one_in_a_fault_ends_the_dialogue() {
    let (mut dialogue, step, _) = pointing_dialogue();
    let point = step.motion.unwrap();
    let step = dialogue.on_motion_status(
        &failed(point.request_id, FailureReason::Unreachable),
        SECOND,
    );
    let q = step.question.expect("described instead");
    assert_eq!(q.kind(), Ok(QuestionKind::AskDescribe));
    assert!(
        q.text.as_str().starts_with("is it the "),
        "{}",
        q.text.as_str()
    );
    let (mut dialogue, step, _) = pointing_dialogue();
    let point = step.motion.unwrap();
    let step = dialogue.on_motion_status(
        &failed(point.request_id, FailureReason::ControllerFault),
        SECOND,
    );
    assert_eq!(step.events[0].kind(), Ok(DialogueEventKind::GaveUp));
    assert!(step.motion.is_none(), "no motion after a fault");
    assert!(!dialogue.is_running());
}

#[test]
fn every_wait_has_a_deadline() {
    // Pointing that never reports back.
    let (mut dialogue, _, g) = pointing_dialogue();
    let mut now = 0;
    while dialogue.is_running() && now < 40 * SECOND {
        now += SECOND / 2;
        dialogue.on_grounding(&g, now);
        let step = dialogue.on_tick(now);
        if let Some(e) = step.events.first() {
            assert_eq!(e.kind(), Ok(DialogueEventKind::GaveUp));
            assert!(
                e.text.as_str().contains("did not get there"),
                "{}",
                e.text.as_str()
            );
        }
    }
    assert!(
        !dialogue.is_running(),
        "gave up after the pointing deadline"
    );
    assert!(now > 30 * SECOND);

    // A re-grounding that never comes back: the dialogue goes on without it.
    let (mut dialogue, q) = asked(&g);
    assert!(
        dialogue
            .on_answer(&said("the one next to the bowl", &q), 0)
            .reground
            .is_some()
    );
    let mut now = 0;
    let mut went_on = false;
    while now < 10 * SECOND && !went_on {
        now += SECOND / 2;
        dialogue.on_grounding(&g, now);
        let step = dialogue.on_tick(now);
        went_on = step.question.is_some() || step.motion.is_some();
    }
    assert!(
        went_on && now > 5 * SECOND,
        "went on after the re-grounding deadline"
    );

    // A grasp whose status never comes.
    let (mut dialogue, q) = asked(&g);
    assert!(dialogue.on_answer(&said("green", &q), 0).grasping.is_some());
    let step = dialogue.on_tick(121 * SECOND);
    assert_eq!(step.events[0].kind(), Ok(DialogueEventKind::GaveUp));
    assert!(step.motion.is_none(), "the arm is left where it is");
}

#[test]
fn a_stopped_grasp_is_not_tried_again() {
    let (mut dialogue, q) = asked(&two_candidates());
    let grasp = dialogue.on_answer(&said("green", &q), 0).motion.unwrap();
    let step =
        dialogue.on_motion_status(&failed(grasp.request_id, FailureReason::Preempted), SECOND);
    assert_eq!(
        step.events.last().unwrap().kind(),
        Ok(DialogueEventKind::GaveUp)
    );
    assert!(step.motion.is_none(), "nothing moves after a stop");
    assert!(!dialogue.is_running());
}

#[test]
fn a_stop_or_another_request_while_pointing_ends_the_dialogue_and_nothing_moves() {
    for (reason, words) in [
        (
            FailureReason::Stopped,
            "Say resume, or use igrasp arm resume.",
        ),
        (FailureReason::Preempted, "another request took over my arm"),
    ] {
        let (mut dialogue, step, g) = pointing_dialogue();
        let point = step.motion.unwrap();
        let step = dialogue.on_motion_status(&failed(point.request_id, reason), SECOND);
        assert_eq!(step.events[0].kind(), Ok(DialogueEventKind::GaveUp));
        assert!(step.motion.is_none(), "{reason:?}: nothing moves");
        assert!(step.question.is_none(), "{reason:?}: nothing asked");
        let said = step.said.unwrap();
        assert!(said.text.as_str().contains(words), "{}", said.text.as_str());
        assert!(!dialogue.is_running());
        // It waits: later groundings of the query start nothing, and time moves nothing.
        assert!(dialogue.on_grounding(&g, 2 * SECOND).is_empty());
        assert!(dialogue.on_tick(200 * SECOND).is_empty());
    }
}

#[test]
fn a_motion_refused_for_a_stale_scene_is_sent_again_with_the_next_grounding() {
    let (mut dialogue, step, g) = pointing_dialogue();
    let point = step.motion.unwrap();
    let step =
        dialogue.on_motion_status(&failed(point.request_id, FailureReason::StaleScene), SECOND);
    assert!(step.is_empty(), "it waits: {step:?}");
    assert!(dialogue.is_running());
    let again = dialogue.on_grounding(&g, 2 * SECOND).motion.unwrap();
    assert_eq!(again.kind, MotionKind::PointAt as u8);
    assert_ne!(again.request_id, point.request_id, "a request of its own");
    assert_eq!(again.target_in_base, point.target_in_base);
    // Sent once: the next grounding sends nothing more.
    assert!(dialogue.on_grounding(&g, 3 * SECOND).motion.is_none());
    // Done, the question that waited for the pointing is asked.
    let asked = dialogue.on_motion_status(&done(again.request_id), 4 * SECOND);
    assert_eq!(asked.question.unwrap().kind(), Ok(QuestionKind::AskPoint));
}

#[test]
fn a_scene_that_stays_stale_is_said_after_a_few_resends() {
    let (mut dialogue, step, g) = pointing_dialogue();
    let mut point = step.motion.unwrap();
    for k in 0..planner_proc::MAX_STALE_RESENDS as u64 {
        let stale = failed(point.request_id, FailureReason::StaleScene);
        assert!(
            dialogue
                .on_motion_status(&stale, (2 * k + 1) * SECOND)
                .is_empty()
        );
        point = dialogue
            .on_grounding(&g, (2 * k + 2) * SECOND)
            .motion
            .unwrap();
    }
    let stale = failed(point.request_id, FailureReason::StaleScene);
    let step = dialogue.on_motion_status(&stale, 10 * SECOND);
    assert!(step.motion.is_none(), "not sent again: {step:?}");
    let said = step.said.unwrap();
    assert!(
        said.text.as_str().contains("too old"),
        "{}",
        said.text.as_str()
    );
    // Without the pointing, the object is described instead.
    assert_eq!(step.question.unwrap().kind(), Ok(QuestionKind::AskDescribe));
}

#[test]
fn a_stop_during_the_farewell_pointing_sends_the_arm_nowhere() {
    let config = Config::defaults().unwrap();
    let mut g = two_candidates();
    g.n_objects = 1;
    g.objects[0].grasp_status = shm_types::GraspStatus::TooWide as u32;
    for reason in [FailureReason::Stopped, FailureReason::Preempted] {
        let mut dialogue = Dialogue::new(&config.planner).unwrap();
        let point = dialogue.on_grounding(&g, 0).motion.unwrap();
        let step = dialogue.on_motion_status(&failed(point.request_id, reason), SECOND);
        assert!(step.motion.is_none(), "{reason:?}: no home after the stop");
        assert!(step.said.is_some(), "{reason:?}: says why");
        assert!(!dialogue.is_running());
    }
}

#[test]
fn resume_said_after_a_stop_leaves_it_and_is_not_grounded() {
    let config = Config::defaults().unwrap();
    let mut dialogue = Dialogue::new(&config.planner).unwrap();
    let query = |query_id, text| shm_types::Query {
        query_id,
        text: Text::new(text),
        ..Default::default()
    };
    let step = dialogue.on_query(&query(4, "Resume, please"));
    let resume = step.motion.unwrap();
    assert_eq!(resume.kind, MotionKind::Resume as u8);
    assert_eq!(
        step.said.unwrap().text.as_str(),
        "Resuming: my arm takes requests again."
    );
    // Its grounding starts no dialogue; a request is left to its grounding.
    let mut g = two_candidates();
    g.query_id = 4;
    assert!(dialogue.on_grounding(&g, SECOND).is_empty());
    // Nor does a late grounding of the query the stop ended (perception grounds it still).
    let (mut stopped, step, g) = pointing_dialogue();
    let point = step.motion.unwrap();
    stopped.on_motion_status(&failed(point.request_id, FailureReason::Stopped), SECOND);
    assert!(stopped.on_query(&query(9, "resume")).motion.is_some());
    assert!(
        stopped.on_grounding(&g, 2 * SECOND).is_empty(),
        "the ended dialogue restarted"
    );
    for text in ["give me the apple", "resume the apple", "don't resume", ""] {
        assert!(dialogue.on_query(&query(5, text)).is_empty(), "{text}");
    }
}

#[test]
fn a_declined_object_is_pointed_at_then_the_arm_goes_home() {
    let config = Config::defaults().unwrap();
    let mut g = two_candidates();
    g.n_objects = 1;
    g.objects[0].grasp_status = shm_types::GraspStatus::TooWide as u32;
    let mut dialogue = Dialogue::new(&config.planner).unwrap();
    let step = dialogue.on_grounding(&g, 0);
    assert!(step.declined.is_some());
    let point = step.motion.unwrap();
    let step = dialogue.on_motion_status(&done(point.request_id), SECOND);
    assert_eq!(step.motion.unwrap().kind, MotionKind::GoHome as u8);
    assert!(!dialogue.is_running());
}

/// Red, green and blue candidates in a row, equally likely.
fn three_colours() -> GroundingResult {
    let mut g = two_candidates();
    let mut blue = g.objects[1];
    blue.id = 12;
    blue.centre_px = [320.0, 240.0];
    blue.centroid_in_base_m = [0.5, 0.0, 0.04];
    blue.color_prob = [0.0; shm_types::N_COLORS];
    blue.color_prob[shm_types::COLORS.iter().position(|c| *c == "blue").unwrap()] = 1.0;
    g.push(blue);
    g
}

/// FETCH points at one of [`three_colours`] and hears `reply`: the belief after it, and the
/// object pointed at.
fn pointed_and_told(reply: &str) -> (Vec<f64>, usize) {
    let config = Config::defaults().unwrap();
    let g = three_colours();
    let mut dialogue = Dialogue::with_method(&config.planner, Method::Fetch, 1).unwrap();
    let point = dialogue.on_grounding(&g, 0).motion.expect("points first");
    let pointed = (0..3)
        .find(|&i| g.objects[i].id == point.object_id)
        .expect("at a candidate");
    let q = dialogue
        .on_motion_status(&done(point.request_id), SECOND)
        .question
        .expect("do you mean this one?");
    dialogue.on_answer(&said(reply, &q), 2 * SECOND);
    let b = dialogue.belief().expect("still running");
    ((0..3).map(|i| b.as_array()[i]).collect(), pointed)
}

#[test]
fn a_no_that_names_a_colour_is_a_no_and_the_colour_too() {
    let colours = ["red", "green", "blue"];
    let (plain, pointed) = pointed_and_told("no");
    // One of the two left is named, the other is not.
    let (named, other) = match pointed {
        0 => (1, 2),
        1 => (2, 0),
        _ => (0, 1),
    };
    assert!((plain[named] - plain[other]).abs() < 1e-9, "{plain:?}");
    let reply = format!("no, it's the {} one", colours[named]);
    let (told, pointed_again) = pointed_and_told(&reply);
    assert_eq!(
        pointed_again, pointed,
        "the same seed points at the same one"
    );
    assert!(told[pointed] < 0.05, "{told:?}");
    assert!(told[named] > 10.0 * told[other], "{reply}: {told:?}");
}
