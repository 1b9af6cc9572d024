//! Frame-to-grounding latency of the perception stage on a 640 x 480 D415-like frame of a
//! seeded scene with 10 objects, by stage: table plane and clusters, attributes (colour model
//! and image encoder), grounding (text encoder and the four parts), grasp poses; and a new
//! query re-grounded on the kept frame. The models run on one ONNX Runtime thread.
//!
//! `cargo bench -p perception_proc --bench perception`

use criterion::{Criterion, criterion_group, criterion_main};
use igrasp_config::Config;
use perception_proc::{Perception, StageTimes};
use shm_types::{FrameView, GroundingResult};
use sim::{Catalog, Renderer, Scene, SceneLayout, SensorNoise};
use std::hint::black_box;
use std::time::Duration;

fn perception(c: &mut Criterion) {
    let config = Config::defaults().expect("defaults");
    let layout = SceneLayout {
        min_objects: 10,
        max_objects: 10,
        ..Default::default()
    };
    let catalog = Catalog::builtin().expect("catalog");
    let header = sim::frame_header(&config.camera);
    let mut stage = Perception::from_config(&config).expect("models: run tools/setup.sh");
    let mut out = GroundingResult::default();
    let query = "the red cup next to the bowl on the left";
    // The first seeded scene of ten objects in which perception finds all ten.
    let mut payload = vec![0; header.payload_len()];
    for seed in 1.. {
        let scene = Scene::generate(&catalog, &layout, seed);
        Renderer::new(&scene).render(&header, &SensorNoise::d415(seed), &mut payload, None);
        let frame = FrameView::new(&header, &payload).expect("frame");
        stage.process(&frame, query, &mut out).expect("process");
        if scene.objects.len() == 10 && out.objects().len() == 10 {
            break;
        }
    }
    let frame = FrameView::new(&header, &payload).expect("frame");

    let mut g = c.benchmark_group("perception");
    g.bench_function("frame_to_grounding", |b| {
        b.iter(|| {
            stage
                .process(black_box(&frame), query, &mut out)
                .expect("process")
        })
    });
    type Pick = fn(&StageTimes) -> u64;
    let stages: [(&str, Pick); 4] = [
        ("stage/plane_and_clusters", |t| t.objectness_ns),
        ("stage/attributes", |t| t.attributes_ns),
        ("stage/grounding", |t| t.grounding_ns),
        ("stage/grasp_poses", |t| t.grasps_ns),
    ];
    for (name, pick) in stages {
        // The whole frame runs each iteration; only this stage's share is counted.
        g.bench_function(name, |b| {
            b.iter_custom(|n| {
                let mut total = 0;
                for _ in 0..n {
                    stage.process(&frame, query, &mut out).expect("process");
                    total += pick(&stage.times());
                }
                Duration::from_nanos(total)
            })
        });
    }
    g.bench_function("new_query_on_kept_frame", |b| {
        b.iter(|| {
            stage
                .reground(black_box("give me something to drink"), &mut out)
                .expect("reground")
        })
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().measurement_time(Duration::from_secs(4)).sample_size(40);
    targets = perception
}
criterion_main!(benches);
