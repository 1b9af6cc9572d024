//! The synthetic world as processes: the camera publishes noisy frames of a seeded scene and its
//! ground truth, replays recorded frames bit for bit, and perception re-grounds the latest
//! frame the moment a new query arrives.

use igrasp_config::Config;
use igrasp_tests::harness::{Spawned, eventually, unique_prefix, workspace_bin};
use node::ipc::Ipc;
use shm_types::{GroundingResult, ObjectPoses, Query, SceneTruth, Text};
use sim::{Catalog, Renderer, Scene, SceneLayout, SensorNoise};
use std::time::Duration;

fn config(prefix: &str) -> Config {
    let mut c = Config::defaults().unwrap();
    c.ipc.prefix = prefix.to_owned();
    c
}

fn stop(mut p: Spawned) {
    p.signal(libc::SIGTERM);
    let status = p.wait_exit(Duration::from_secs(20));
    assert_eq!(status.code(), Some(0), "{}", p.log_text());
}

#[test]
fn the_camera_publishes_a_seeded_scene_its_truth_and_noisy_frames() {
    let prefix = unique_prefix("world");
    let c = config(&prefix);
    let observer = Ipc::open("observer", &c.ipc).unwrap();
    let mut truths = observer.subscriber::<SceneTruth>().unwrap();
    let header = sim::frame_header(&c.camera);
    let mut frames = observer.frame_subscriber(header.payload_len()).unwrap();
    let mut camera = Spawned::start(
        &workspace_bin("sim"),
        &["camera", "--scene-seed", "5"],
        &prefix,
    );
    camera.wait_ready();
    let truth = eventually(&observer, "truth", || truths.receive().unwrap());
    let scene = Scene::generate(&Catalog::builtin().unwrap(), &SceneLayout::default(), 5);
    assert_eq!(truth, scene.truth());
    assert_eq!(truth.objects().len(), scene.objects.len());
    assert_eq!(
        truth.objects()[0].category.as_str(),
        scene.objects[0].category()
    );
    let first = eventually(&observer, "frame", || frames.receive().unwrap());
    let second = eventually(&observer, "frame", || frames.receive().unwrap());
    assert_ne!(
        first.payload(),
        second.payload(),
        "every frame has its own sensor noise"
    );
    stop(camera);
}

#[test]
fn a_recording_replays_bit_for_bit() {
    let prefix = unique_prefix("replay");
    let c = config(&prefix);
    let header = sim::frame_header(&c.camera);
    let dir = std::env::temp_dir().join(format!("igrasp_replay_{}", std::process::id()));
    let mut images = Vec::new();
    for seed in [3, 4] {
        let scene = Scene::generate(&Catalog::builtin().unwrap(), &SceneLayout::default(), seed);
        let mut payload = vec![0; header.payload_len()];
        sim::Renderer::new(&scene).render(
            &header,
            &sim::SensorNoise::d415(seed),
            &mut payload,
            None,
        );
        sim::recorded::write_frame(&dir, &format!("{seed:06}"), &header, &payload).unwrap();
        images.push(payload);
    }
    let observer = Ipc::open("observer", &c.ipc).unwrap();
    let mut frames = observer.frame_subscriber(header.payload_len()).unwrap();
    let dir_arg = dir.to_str().unwrap();
    let mut camera = Spawned::start(
        &workspace_bin("sim"),
        &["camera", "--recording", dir_arg],
        &prefix,
    );
    camera.wait_ready();
    let mut seen = [false; 2];
    while !(seen[0] && seen[1]) {
        let f = eventually(&observer, "frame", || frames.receive().unwrap());
        assert_eq!(
            *f.header(),
            shm_types::CameraFrameHeader {
                seq: f.header().seq,
                capture_time_ns: f.header().capture_time_ns,
                trail: f.header().trail,
                ..header
            }
        );
        let k = images
            .iter()
            .position(|i| i == f.payload())
            .expect("a recorded frame");
        seen[k] = true;
    }
    stop(camera);
    // A folder without frames is named, and the camera exits with an error.
    let empty = std::env::temp_dir().join(format!("igrasp_replay_empty_{}", std::process::id()));
    std::fs::create_dir_all(empty.join("rgb")).unwrap();
    std::fs::create_dir_all(empty.join("depth")).unwrap();
    std::fs::copy(dir.join("intrinsics.json"), empty.join("intrinsics.json")).unwrap();
    let mut bad = Spawned::start(
        &workspace_bin("sim"),
        &["camera", "--recording", empty.to_str().unwrap()],
        &prefix,
    );
    let status = bad.wait_exit(Duration::from_secs(20));
    let log = bad.log_text();
    assert_ne!(status.code(), Some(0), "{log}");
    assert!(log.contains("no frame has both"), "{log}");
    std::fs::remove_dir_all(&dir).unwrap();
    std::fs::remove_dir_all(&empty).unwrap();
}

#[test]
fn a_new_query_is_grounded_on_the_latest_frame_at_once() {
    let prefix = unique_prefix("reground");
    let c = config(&prefix);
    let observer = Ipc::open("observer", &c.ipc).unwrap();
    let mut groundings = observer.subscriber::<GroundingResult>().unwrap();
    let queries = observer.publisher::<Query>().unwrap();
    let mut camera = Spawned::start(&workspace_bin("sim"), &["camera"], &prefix);
    camera.wait_ready();
    let mut perception = Spawned::start(&workspace_bin("perception_proc"), &[], &prefix);
    perception.wait_ready();
    let first = eventually(&observer, "grounding", || groundings.receive().unwrap());
    assert_eq!(first.objects().len(), 6);
    // No frames after this: only the kept frame can answer the query.
    stop(camera);
    while groundings.receive().unwrap().is_some() {}
    queries
        .send(Query {
            query_id: 42,
            text: Text::new("give me the banana"),
            ..Default::default()
        })
        .unwrap();
    let g = eventually(&observer, "regrounding", || {
        groundings.receive().unwrap().filter(|g| g.query_id == 42)
    });
    assert_eq!(g.frame_seq, first.frame_seq.max(g.frame_seq));
    let best = (0..g.objects().len())
        .max_by(|&a, &b| {
            g.objects[a]
                .target_score
                .total_cmp(&g.objects[b].target_score)
        })
        .unwrap();
    // The banana is the long yellow object.
    let o = &g.objects[best];
    assert!(o.extent_m[0] > 0.15 && o.color_prob[6] > 0.5, "{o:?}");
    assert!(g.trail.stamps_ns[shm_types::Stage::Perceived as usize] > 0);
    stop(perception);
}

#[test]
fn perception_serves_the_next_frame_after_bad_frames_and_queries() {
    let prefix = unique_prefix("hostile");
    let c = config(&prefix);
    let observer = Ipc::open("observer", &c.ipc).unwrap();
    let mut groundings = observer.subscriber::<GroundingResult>().unwrap();
    let queries = observer.publisher::<Query>().unwrap();
    let header = sim::frame_header(&c.camera);
    let frames = observer.frame_publisher(header.payload_len()).unwrap();
    let mut perception = Spawned::start(&workspace_bin("perception_proc"), &[], &prefix);
    perception.wait_ready();
    let mut good = vec![0; header.payload_len()];
    sim::render(&Scene::default_scene().unwrap(), &header, &mut good);
    // A header the gate refuses (its publisher sizes payloads by the header, so a mismatch is
    // the IPC tests' business), then depth all zeros, then a good frame.
    let mut lying = shm_types::CameraFrameHeader { seq: 1, ..header };
    lying.intrinsics.fx = f64::NAN;
    frames
        .send_with(lying, |p| p.copy_from_slice(&good))
        .unwrap();
    let blind = shm_types::CameraFrameHeader { seq: 2, ..header };
    let rgb_len = (header.width * header.height * 3) as usize;
    frames
        .send_with(blind, |p| {
            p.copy_from_slice(&good);
            p[rgb_len..].fill(0);
        })
        .unwrap();
    let empty = eventually(&observer, "grounding of the blind frame", || {
        groundings.receive().unwrap().filter(|g| g.frame_seq == 2)
    });
    assert_eq!(empty.objects().len(), 0);
    frames
        .send_with(shm_types::CameraFrameHeader { seq: 3, ..header }, |p| {
            p.copy_from_slice(&good)
        })
        .unwrap();
    let g = eventually(&observer, "grounding", || {
        groundings.receive().unwrap().filter(|g| g.frame_seq == 3)
    });
    assert_eq!(g.objects().len(), 6);
    // A query that is not UTF-8 is refused at the gate; the next one is grounded.
    let mut bad = Query {
        query_id: 7,
        text: Text::new("give me the banana"),
        ..Default::default()
    };
    bad.text.bytes[3] = 0xff;
    queries.send(bad).unwrap();
    queries
        .send(Query {
            query_id: 8,
            text: Text::new("give me the banana"),
            ..Default::default()
        })
        .unwrap();
    let g = eventually(&observer, "grounding of query 8", || {
        groundings.receive().unwrap().filter(|g| g.query_id == 8)
    });
    assert_eq!(g.objects().len(), 6);
    perception.signal(libc::SIGTERM);
    assert_eq!(
        perception.wait_exit(Duration::from_secs(20)).code(),
        Some(0)
    );
    let log = perception.log_text();
    assert!(
        log.contains("rejected") && !log.contains("panicked"),
        "{log}"
    );
    assert!(
        !log.contains("query_id=7"),
        "the bad query was used:\n{log}"
    );
}

#[test]
fn the_camera_renders_objects_where_the_arms_world_has_moved_them() {
    let prefix = unique_prefix("moved");
    let c = config(&prefix);
    let observer = Ipc::open("observer", &c.ipc).unwrap();
    let poses_out = observer.publisher::<ObjectPoses>().unwrap();
    let mut truths = observer.subscriber::<SceneTruth>().unwrap();
    let header = sim::frame_header(&c.camera);
    let mut frames = observer.frame_subscriber(header.payload_len()).unwrap();
    let mut camera = Spawned::start(&workspace_bin("sim"), &["camera", "--no-noise"], &prefix);
    camera.wait_ready();
    let scene = Scene::default_scene().unwrap();
    // The fake arm's world: the second object lifted 12 cm and turned a quarter, as a grasp
    // would carry it.
    let mut placed = scene.placed();
    placed[1].position_in_base_m[2] += 0.12;
    let half = std::f64::consts::FRAC_PI_4;
    placed[1].orientation_xyzw = [0.0, 0.0, half.sin(), half.cos()];
    let mut poses = ObjectPoses {
        arm_seq: 1,
        n_objects: placed.len() as u32,
        ..Default::default()
    };
    poses.objects[..placed.len()].copy_from_slice(&placed);
    let truth = eventually(&observer, "the moved truth", || {
        poses_out.send(poses).unwrap();
        std::iter::from_fn(|| truths.receive().unwrap())
            .find(|t| t.objects()[1].position_in_base_m[2] > 0.1)
    });
    assert_eq!(truth, scene.truth_at(&placed));
    let mut expected = vec![0; header.payload_len()];
    let template = sim::frame_header(&c.camera);
    Renderer::with_poses(&scene, &placed).render(
        &template,
        &SensorNoise::NONE,
        &mut expected,
        None,
    );
    let mut still = vec![0; header.payload_len()];
    Renderer::new(&scene).render(&template, &SensorNoise::NONE, &mut still, None);
    assert_ne!(expected, still, "the lift shows in the image");
    eventually(&observer, "a frame of the moved scene", || {
        std::iter::from_fn(|| frames.receive().unwrap())
            .find(|f| f.payload() == expected.as_slice())
    });
    stop(camera);
}
