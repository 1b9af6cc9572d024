//! The shipped models through ONNX Runtime: the Rust `ort` path reproduces the Python reference
//! outputs (tools/train_grounding_models.py wrote them with onnxruntime), and broken models are
//! refused by name.

use perception_proc::models::{ModelError, ModelSet, shipped_models_dir};
use serde_json::Value;
use std::path::Path;

fn golden() -> Value {
    let text = std::fs::read_to_string(shipped_models_dir().join("golden.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

fn flat(v: &Value) -> Vec<f64> {
    match v {
        Value::Array(a) => a.iter().flat_map(flat).collect(),
        Value::Number(n) => vec![n.as_f64().unwrap()],
        _ => panic!("not a number array"),
    }
}

fn assert_close(model: &str, got: &[f32], want: &[f64]) {
    assert_eq!(got.len(), want.len(), "{model}: output size");
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            (f64::from(*g) - w).abs() <= 1e-5,
            "{model}[{k}]: {g} vs Python {w}"
        );
    }
}

#[test]
fn every_model_reproduces_the_python_reference_to_1e_5() {
    let mut set = ModelSet::load("", "").unwrap();
    let g = golden();
    let mut out = Vec::new();
    let input: Vec<f32> = flat(&g["color"]["input"])
        .iter()
        .map(|v| *v as f32)
        .collect();
    set.colors(&input, input.len() / 216, &mut out).unwrap();
    assert_close("color", &out, &flat(&g["color"]["output"]));
    let input: Vec<f32> = flat(&g["object_encoder"]["input"])
        .iter()
        .map(|v| *v as f32)
        .collect();
    let s = set.manifest.image_encoder.crop_px;
    set.encode_images(&input, input.len() / (3 * s * s), &mut out)
        .unwrap();
    assert_close(
        "object_encoder",
        &out,
        &flat(&g["object_encoder"]["output"]),
    );
    let ids: Vec<i64> = flat(&g["text_encoder"]["input"])
        .iter()
        .map(|v| *v as i64)
        .collect();
    set.encode_token_ids(&ids, &mut out).unwrap();
    assert_close("text_encoder", &out, &flat(&g["text_encoder"]["output"]));
    // The tokenizer gives the ids the reference used for "apple drink".
    let mut by_words = Vec::new();
    set.encode_text(&["apple", "drink"], &mut by_words).unwrap();
    assert_eq!(by_words, out);
}

/// A copy of the shipped backend in a fresh folder, with `edit` applied to one file.
fn broken_copy(name: &str, edit: impl FnOnce(&Path)) -> String {
    let dir = std::env::temp_dir().join(format!("igrasp_models_{name}_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for f in std::fs::read_dir(shipped_models_dir()).unwrap() {
        let f = f.unwrap().path();
        std::fs::copy(&f, dir.join(f.file_name().unwrap())).unwrap();
    }
    edit(&dir);
    dir.to_string_lossy().into_owned()
}

fn load_error(dir: &str) -> ModelError {
    match ModelSet::load(dir, "") {
        Ok(_) => panic!("{dir} loaded"),
        Err(e) => e,
    }
}

#[test]
fn a_corrupt_or_missing_model_is_named() {
    let dir = broken_copy("corrupt", |d| {
        let f = d.join("color.onnx");
        let mut bytes = std::fs::read(&f).unwrap();
        let n = bytes.len();
        bytes[n / 2] ^= 0x55;
        std::fs::write(f, bytes).unwrap();
    });
    let e = load_error(&dir);
    assert!(matches!(e, ModelError::Hash { .. }), "{e}");
    assert!(
        e.to_string().contains("color.onnx") && e.to_string().contains("corrupt"),
        "{e}"
    );

    let dir = broken_copy("missing", |d| {
        std::fs::remove_file(d.join("text_encoder.onnx")).unwrap()
    });
    let e = load_error(&dir).to_string();
    assert!(
        e.contains("text_encoder.onnx") && e.contains("cannot read"),
        "{e}"
    );

    let dir = broken_copy("manifest", |d| {
        let f = d.join("manifest.toml");
        let text = std::fs::read_to_string(&f)
            .unwrap()
            .replace("contract = 1", "contract = 7");
        std::fs::write(f, text).unwrap();
    });
    let e = load_error(&dir).to_string();
    assert!(e.contains("manifest.toml") && e.contains("contract"), "{e}");
}

#[test]
fn a_model_whose_shapes_break_the_contract_is_refused() {
    // The colour model where the image encoder should be: the hash matches (the manifest is
    // edited to it), the shapes do not.
    let dir = broken_copy("shapes", |d| {
        let f = d.join("manifest.toml");
        let text = std::fs::read_to_string(&f).unwrap();
        let m: toml::Table = text.parse().unwrap();
        let color_hash = m["color"]["sha256"].as_str().unwrap().to_owned();
        let image_hash = m["image_encoder"]["sha256"].as_str().unwrap().to_owned();
        let text = text
            .replace("file = \"object_encoder.onnx\"", "file = \"color.onnx\"")
            .replace(&image_hash, &color_hash)
            .replace("input = \"crops\"", "input = \"histogram\"")
            .replacen("output = \"embedding\"", "output = \"color_prob\"", 1);
        std::fs::write(f, text).unwrap();
    });
    let e = load_error(&dir);
    assert!(matches!(e, ModelError::Contract { .. }), "{e}");
    let e = e.to_string();
    assert!(
        e.contains("color.onnx") && e.contains("contract wants"),
        "{e}"
    );
}
