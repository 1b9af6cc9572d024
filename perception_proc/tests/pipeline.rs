//! The whole perception stage on rendered scenes: objects found from depth, colours, grounding
//! by the query, grasp poses.

use igrasp_config::Config;
use perception_proc::Perception;
use shm_types::{COLORS, FrameView, GraspStatus, GroundingResult, Validate};
use sim::{Renderer, Scene, SensorNoise};

fn frame_of(scene: &Scene, config: &Config, seed: u64) -> (shm_types::CameraFrameHeader, Vec<u8>) {
    let header = sim::frame_header(&config.camera);
    let mut payload = vec![0; header.payload_len()];
    Renderer::new(scene).render(&header, &SensorNoise::d415(seed), &mut payload, None);
    (header, payload)
}

/// Index of the grounded object nearest the scene object `k`.
fn nearest(g: &GroundingResult, scene: &Scene, k: usize) -> usize {
    let t = scene.objects[k].centre();
    let d = |c: [f64; 3]| (c[0] - f64::from(t.x)).hypot(c[1] - f64::from(t.y));
    (0..g.objects().len())
        .min_by(|&a, &b| {
            d(g.objects[a].centroid_in_base_m).total_cmp(&d(g.objects[b].centroid_in_base_m))
        })
        .unwrap()
}

fn best(g: &GroundingResult) -> usize {
    (0..g.objects().len())
        .max_by(|&a, &b| {
            g.objects[a]
                .target_score
                .total_cmp(&g.objects[b].target_score)
        })
        .unwrap()
}

#[test]
fn the_query_changes_the_scores_and_every_object_is_described() {
    let config = Config::defaults().unwrap();
    let scene = Scene::default_scene().unwrap();
    let (header, payload) = frame_of(&scene, &config, 1);
    let frame = FrameView::new(&header, &payload).unwrap();
    let mut perception = Perception::from_config(&config).unwrap();
    let mut g = GroundingResult::default();
    perception
        .process(&frame, "give me the apple", &mut g)
        .unwrap();
    assert!(g.validate().is_ok());
    assert_eq!(g.objects().len(), scene.objects.len());
    for (k, object) in scene.objects.iter().enumerate() {
        let found = &g.objects[nearest(&g, &scene, k)];
        let colour = (0..COLORS.len())
            .max_by(|&a, &b| found.color_prob[a].total_cmp(&found.color_prob[b]))
            .unwrap();
        assert_eq!(COLORS[colour], object.color(), "{}", object.entry.name);
        assert!(
            (found.extent_m[2] - f64::from(object.size_m[2])).abs() < 0.01,
            "{} height",
            object.entry.name
        );
        assert_eq!(
            found.grasp(),
            GraspStatus::Graspable,
            "{}",
            object.entry.name
        );
        assert!(found.grasp_width_m <= 0.08);
    }
    // The apples lead, everything else is far behind.
    let (red, green) = (nearest(&g, &scene, 0), nearest(&g, &scene, 1));
    for (k, o) in g.objects().iter().enumerate() {
        if k != red && k != green {
            assert!(
                o.target_score
                    < 0.1
                        * g.objects[red]
                            .target_score
                            .min(g.objects[green].target_score),
                "{k}: {}",
                o.target_score
            );
        }
    }
    // A new query on the same frame, at once.
    assert!(perception.reground("the banana", &mut g).unwrap());
    assert_eq!(best(&g), nearest(&g, &scene, 3));
    perception.reground("the green apple", &mut g).unwrap();
    assert_eq!(best(&g), green);
    perception.reground("something to drink", &mut g).unwrap();
    assert_eq!(best(&g), nearest(&g, &scene, 4));
    perception
        .reground("the fruit next to the cup", &mut g)
        .unwrap();
    assert_eq!(best(&g), red);
    // No prior: every object alike.
    perception.reground("give me that one", &mut g).unwrap();
    assert!(g.objects().iter().all(|o| o.target_score == 1.0));
    perception.reground("the zebra", &mut g).unwrap();
    assert!(g.objects().iter().all(|o| o.target_score == 1.0));
}

#[test]
fn a_frame_without_depth_gives_no_objects_and_the_next_frame_is_served() {
    let config = Config::defaults().unwrap();
    let scene = Scene::default_scene().unwrap();
    let (header, mut payload) = frame_of(&scene, &config, 2);
    let mut perception = Perception::from_config(&config).unwrap();
    let mut g = GroundingResult::default();
    let good = payload.clone();
    let n = header.width as usize * header.height as usize * 3;
    payload[n..].fill(0);
    perception
        .process(
            &FrameView::new(&header, &payload).unwrap(),
            "the apple",
            &mut g,
        )
        .unwrap();
    assert_eq!(g.objects().len(), 0);
    perception
        .process(
            &FrameView::new(&header, &good).unwrap(),
            "the apple",
            &mut g,
        )
        .unwrap();
    assert_eq!(g.objects().len(), scene.objects.len());
    // A header that disagrees with its payload never reaches the stage.
    assert!(FrameView::new(&header, &good[..good.len() - 1]).is_err());
    // A 10 kB query is grounded on its first words.
    let long = format!("the banana {}", "and ".repeat(2500));
    perception.reground(&long, &mut g).unwrap();
    assert_eq!(best(&g), nearest(&g, &scene, 3));
}

#[test]
fn a_frame_whose_camera_pose_is_not_the_configured_one_is_refused_and_groundings_carry_it() {
    let config = Config::defaults().unwrap();
    let scene = Scene::default_scene().unwrap();
    let (mut header, payload) = frame_of(&scene, &config, 1);
    let perception = Perception::from_config(&config).unwrap();
    assert_eq!(perception.refuses(&header), None);
    // The camera said to be 2 cm off (a frame from another cell's camera, or a stale header).
    header.camera_in_base.translation_m[0] += 0.02;
    let why = perception.refuses(&header).expect("refused");
    assert!(
        why.contains("20.0 mm") && why.contains("[camera] camera_in_base"),
        "{why}"
    );
    // What is perceived is placed with the configured pose, and says so.
    let mut perception = perception;
    let (header, _) = frame_of(&scene, &config, 1);
    let frame = FrameView::new(&header, &payload).unwrap();
    let mut g = GroundingResult::default();
    perception
        .process(&frame, "give me the apple", &mut g)
        .unwrap();
    assert_eq!(
        g.camera_in_base,
        perception_proc::configured_camera(&config)
    );
}
