//! The `clip` backend through the same contract, with the tiny random model of CLIP's shapes
//! that tools/make_tiny_clip.py writes: our BPE tokenizer gives Hugging Face's CLIPTokenizer's
//! ids, both encoders reproduce onnxruntime's Python outputs, and the whole stage runs on it.

use igrasp_config::Config;
use perception_proc::Perception;
use perception_proc::models::{ModelSet, Tokenizer};
use serde_json::Value;
use shm_types::{FrameView, GroundingResult, Validate};
use std::path::PathBuf;

fn fixture() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/tiny_clip")
}

fn golden() -> Value {
    serde_json::from_str(&std::fs::read_to_string(fixture().join("golden.json")).unwrap()).unwrap()
}

fn floats(v: &Value) -> Vec<f64> {
    match v {
        Value::Array(a) => a.iter().flat_map(floats).collect(),
        Value::Number(n) => vec![n.as_f64().unwrap()],
        _ => panic!("not numbers"),
    }
}

#[test]
fn the_tokenizer_matches_hugging_face_and_the_encoders_match_python() {
    let dir = fixture();
    let mut set = ModelSet::load(dir.to_str().unwrap(), "").unwrap();
    assert_eq!(set.embedding_dim(), 512);
    let g = golden();
    let Tokenizer::Clip(clip, _) = &set.tokenizer else {
        panic!("a clip_bpe tokenizer")
    };
    let clip = clip.clone();
    let mut out = Vec::new();
    for (k, sentence) in g["sentences"].as_array().unwrap().iter().enumerate() {
        let want: Vec<i64> = g["token_ids"][k]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_i64().unwrap())
            .collect();
        let mut ids = vec![0; 77];
        clip.encode(sentence.as_str().unwrap(), &mut ids);
        assert_eq!(ids, want, "{sentence}");
        set.encode_token_ids(&ids, &mut out).unwrap();
        let py = floats(&g["text_output"][k]);
        assert_eq!(out.len(), py.len());
        for (a, b) in out.iter().zip(&py) {
            assert!((f64::from(*a) - b).abs() <= 1e-5, "text {k}: {a} vs {b}");
        }
    }
    let side = 224;
    let mut input = Vec::with_capacity(2 * 3 * side * side);
    for n in 0..2 {
        for c in 0..3 {
            for i in 0..side {
                for j in 0..side {
                    input.push(((7 * n + 3 * c + 5 * i + 11 * j) % 17) as f32 / 17.0);
                }
            }
        }
    }
    set.encode_images(&input, 2, &mut out).unwrap();
    let py = floats(&g["image_output"]);
    assert_eq!(out.len(), py.len());
    for (k, (a, b)) in out.iter().zip(&py).enumerate() {
        assert!((f64::from(*a) - b).abs() <= 1e-5, "image [{k}]: {a} vs {b}");
    }
}

#[test]
fn the_stage_runs_on_the_clip_backend() {
    let mut config = Config::defaults().unwrap();
    config.perception.models_dir = fixture().to_string_lossy().into_owned();
    let scene = sim::Scene::default_scene().unwrap();
    let header = sim::frame_header(&config.camera);
    let mut payload = vec![0; header.payload_len()];
    sim::render(&scene, &header, &mut payload);
    let frame = FrameView::new(&header, &payload).unwrap();
    let mut perception = Perception::from_config(&config).unwrap();
    let mut g = GroundingResult::default();
    perception
        .process(&frame, "give me the red apple", &mut g)
        .unwrap();
    assert!(g.validate().is_ok());
    assert_eq!(g.objects().len(), scene.objects.len());
    // Random weights rank nothing meaningfully; the scores are still a softmax scaled to the
    // best (times the colour part), so in [0, 1] with a best object.
    assert!(
        g.objects()
            .iter()
            .all(|o| (0.0..=1.0).contains(&o.target_score))
    );
    // Without a subject or colour word there is no prior, whatever the backend.
    perception.reground("give me that one", &mut g).unwrap();
    assert!(g.objects().iter().all(|o| o.target_score == 1.0));
}
