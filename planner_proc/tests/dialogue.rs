//! The live dialogue on the default synthetic scene: rendered, perceived and grounded for the
//! user's query, asked about by Attr-POMDP and answered by the simulated user, it ends by
//! grasping the target.

use igrasp_config::Config;
use perception_proc::Perception;
use planner_proc::Dialogue;
use shm_types::{
    FrameView, GroundingResult, MotionKind, MotionState, MotionStatus, PinholeCamera, vocabulary,
};
use sim::{Scene, SimulatedUser, TargetTruth};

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

#[test]
fn asks_then_grasps_the_green_apple() {
    let config = Config::defaults().unwrap();
    let scene = Scene::default_scene().unwrap();
    let g = grounded_scene(&config, &scene);
    let target = target_index(&g, &scene);
    let camera = PinholeCamera::of(&sim::frame_header(&config.camera));
    let [u, v] = camera
        .project(scene.target_object().centre().as_dvec3().to_array())
        .unwrap();
    let location = vocabulary::location_cell(
        u / f64::from(config.camera.width_px),
        v / f64::from(config.camera.height_px),
    );
    let mut user = SimulatedUser::new(
        TargetTruth {
            color: scene.target_object().color_index(),
            location,
        },
        1.0,
        7,
    );

    let mut dialogue = Dialogue::new(&config.planner).unwrap();
    let mut step = dialogue.on_grounding(&g);
    let mut asked = Vec::new();
    let mut first_offered = Vec::new();
    while step.finished.is_none() {
        if let Some(point) = step.motion {
            // Pointing first; the question comes once the arm reports that it points.
            assert_eq!(point.kind, MotionKind::PointAt as u8);
            assert!(step.question.is_none(), "asked before pointing");
            let done = MotionStatus {
                request_id: point.request_id,
                state: MotionState::Done as u8,
                ..Default::default()
            };
            step = dialogue.on_motion_status(&done);
        }
        let question = step.question.expect("a question until the grasp");
        if asked.is_empty() {
            first_offered = question
                .offered()
                .iter()
                .map(|v| shm_types::COLORS[usize::from(*v)])
                .collect::<Vec<_>>();
        }
        asked.push(question.text.as_str().to_owned());
        let answer = user.answer(&question, Some(target));
        step = dialogue.on_answer(&answer);
        assert!(asked.len() <= 10);
    }
    let (grasped, questions) = step.finished.unwrap();
    assert_eq!(grasped, target, "asked {asked:?}");
    assert!(questions >= 1, "two apples: the robot must ask");
    let grasp = step.motion.unwrap();
    assert_eq!(
        (grasp.kind, grasp.object_id),
        (MotionKind::Grasp as u8, g.objects[target].id)
    );
    assert!(asked[0].starts_with("what is the"), "{asked:?}");
    // "give me the apple" leaves only the apples: the colour question offers their colours.
    assert_eq!(first_offered, vec!["red", "green"], "{asked:?}");
    // The same query does not start again on the next frame.
    assert_eq!(dialogue.on_grounding(&g), Default::default());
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
    let mut plate = shm_types::ObjectGrounding {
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
    let step = dialogue.on_grounding(&g);
    assert!(step.finished.is_none());
    assert_eq!(step.declined, Some((0, shm_types::GraspStatus::TooWide)));
    let say = step.question.unwrap();
    assert_eq!(say.kind, shm_types::QuestionKind::Inform as u8);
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
    assert_eq!(dialogue.on_grounding(&g), Default::default());
}
