//! `manifest.toml`: which files make a grounding backend and the contract's parameters.

use super::ModelError;
use crate::features::CropPolicy;
use serde::Deserialize;
use shm_types::COLORS;
use std::path::Path;

/// The contract version this code implements.
pub const CONTRACT: u32 = 1;
/// Most categories an image encoder may score.
pub const MAX_CATEGORIES: usize = 256;

/// A backend's manifest.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// "synthetic" or "clip".
    pub backend: String,
    /// Contract version; must be [`CONTRACT`].
    pub contract: u32,
    /// Category names the image encoder's output indexes (synthetic) or the prompts' subjects.
    #[serde(default)]
    pub categories: Vec<String>,
    /// The colour vocabulary of the colour model's outputs; must be [`COLORS`].
    pub colors: Vec<String>,
    /// The colour classifier.
    pub color: ModelFile,
    /// The image encoder.
    pub image_encoder: ImageEncoderSpec,
    /// The text encoder.
    pub text_encoder: TextEncoderSpec,
    /// How embeddings compare.
    pub similarity: Similarity,
}

/// An ONNX file and its tensor names.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelFile {
    /// File name, beside the manifest.
    pub file: String,
    /// SHA-256 of the file, lower-case hex.
    pub sha256: String,
    /// Input tensor name.
    pub input: String,
    /// Output tensor name.
    pub output: String,
}

/// The image encoder and how its crops are made.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImageEncoderSpec {
    /// File name.
    pub file: String,
    /// SHA-256, lower-case hex.
    pub sha256: String,
    /// Input tensor name (N x 3 x crop_px x crop_px, f32).
    pub input: String,
    /// Output tensor name (N x D, f32).
    pub output: String,
    /// "aligned_metric" or "box".
    pub crop: String,
    /// Side of the crop, pixels.
    pub crop_px: usize,
    /// Side of an aligned-metric crop at the object, m.
    #[serde(default)]
    pub window_m: f64,
    /// Growth of a box crop on each side, fraction of its longer side.
    #[serde(default)]
    pub margin: f64,
    /// Per-channel mean subtracted from RGB in [0, 1].
    pub mean: [f32; 3],
    /// Per-channel standard deviation divided by after the mean.
    pub std: [f32; 3],
}

/// The text encoder and its tokenizer.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TextEncoderSpec {
    /// File name.
    pub file: String,
    /// SHA-256, lower-case hex.
    pub sha256: String,
    /// Input tensor name (1 x max_tokens, i64).
    pub input: String,
    /// Output tensor name (1 x D, f32).
    pub output: String,
    /// Token ids per query; shorter phrases are padded with 0.
    pub max_tokens: usize,
    /// "words": catalog words and phrases from `vocab`, line k is id k, 0 is unknown/padding;
    /// "clip_bpe": CLIP's byte-level BPE from `vocab` (vocab.json) and `merges` (merges.txt).
    pub tokenizer: String,
    /// The vocabulary file.
    pub vocab: String,
    /// Its SHA-256.
    pub vocab_sha256: String,
    /// The BPE merges file ("clip_bpe" only).
    #[serde(default)]
    pub merges: String,
    /// Its SHA-256.
    #[serde(default)]
    pub merges_sha256: String,
    /// The text encoded for a subject phrase, `{}` standing for the phrase ("a photo of a {}").
    #[serde(default = "bare_prompt")]
    pub prompt: String,
}

fn bare_prompt() -> String {
    "{}".to_owned()
}

/// How an image and a text embedding are compared.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Similarity {
    /// "dot": the plain dot product, already a probability (synthetic); "cosine": cosine
    /// similarity, turned into a score by a softmax over the objects at `temperature`.
    pub kind: String,
    /// Softmax temperature of "cosine".
    #[serde(default)]
    pub temperature: f64,
}

/// A manifest entry that breaks the contract: its key, and what is wrong with its value.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("`{key}` {why}")]
pub struct ManifestBreach {
    /// The key, dotted (`image_encoder.crop_px`).
    pub key: &'static str,
    /// What is wrong.
    pub why: String,
}

impl ManifestBreach {
    fn new(key: &'static str, why: impl Into<String>) -> Self {
        Self {
            key,
            why: why.into(),
        }
    }
}

impl Manifest {
    /// Reads and checks `<dir>/manifest.toml`.
    pub fn load(dir: &Path) -> Result<Self, ModelError> {
        let file = dir.join("manifest.toml");
        let text = std::fs::read_to_string(&file).map_err(|e| ModelError::Read {
            file: file.clone(),
            message: e.to_string(),
        })?;
        let m: Manifest = toml::from_str(&text).map_err(|e| ModelError::Manifest {
            file: file.clone(),
            message: e.to_string().trim_end().to_owned(),
        })?;
        m.check().map_err(|breach| ModelError::Manifest {
            file,
            message: breach.to_string(),
        })?;
        Ok(m)
    }

    fn check(&self) -> Result<(), ManifestBreach> {
        if self.contract != CONTRACT {
            return Err(ManifestBreach::new(
                "contract",
                format!(
                    "= {}; this perception implements contract {CONTRACT}",
                    self.contract
                ),
            ));
        }
        if !["synthetic", "clip"].contains(&self.backend.as_str()) {
            return Err(ManifestBreach::new(
                "backend",
                format!("= {:?}; allowed \"synthetic\", \"clip\"", self.backend),
            ));
        }
        if self.colors.iter().map(String::as_str).ne(COLORS) {
            return Err(ManifestBreach::new("colors", format!("must be {COLORS:?}")));
        }
        if self.categories.len() > MAX_CATEGORIES
            || (self.backend == "synthetic" && self.categories.is_empty())
        {
            return Err(ManifestBreach::new(
                "categories",
                format!("needs 1 to {MAX_CATEGORIES} names"),
            ));
        }
        let e = &self.image_encoder;
        if !(8..=512).contains(&e.crop_px) {
            return Err(ManifestBreach::new(
                "image_encoder.crop_px",
                format!("= {}; allowed 8 to 512", e.crop_px),
            ));
        }
        self.crop_policy()?;
        if !e.std.iter().all(|s| s.is_finite() && *s > 0.0) || !e.mean.iter().all(|m| m.is_finite())
        {
            return Err(ManifestBreach::new(
                "image_encoder.std",
                "must be positive and `mean` finite",
            ));
        }
        let t = &self.text_encoder;
        if !(1..=77).contains(&t.max_tokens) {
            return Err(ManifestBreach::new(
                "text_encoder.max_tokens",
                format!("= {}; allowed 1 to 77", t.max_tokens),
            ));
        }
        match t.tokenizer.as_str() {
            "words" => {}
            "clip_bpe" if !t.merges.is_empty() => {}
            "clip_bpe" => {
                return Err(ManifestBreach::new(
                    "text_encoder.merges",
                    "is needed by clip_bpe",
                ));
            }
            k => {
                return Err(ManifestBreach::new(
                    "text_encoder.tokenizer",
                    format!("= {k:?}; allowed \"words\", \"clip_bpe\""),
                ));
            }
        }
        if !t.prompt.contains("{}") {
            return Err(ManifestBreach::new(
                "text_encoder.prompt",
                "must contain {} for the phrase",
            ));
        }
        match self.similarity.kind.as_str() {
            "dot" => Ok(()),
            "cosine" if self.similarity.temperature > 0.0 => Ok(()),
            "cosine" => Err(ManifestBreach::new(
                "similarity.temperature",
                "must be > 0 for cosine",
            )),
            k => Err(ManifestBreach::new(
                "similarity.kind",
                format!("= {k:?}; allowed \"dot\", \"cosine\""),
            )),
        }
    }

    /// The crop policy of the image encoder.
    pub fn crop_policy(&self) -> Result<CropPolicy, ManifestBreach> {
        let e = &self.image_encoder;
        match e.crop.as_str() {
            "aligned_metric" if e.window_m > 0.0 && e.window_m <= 2.0 => {
                Ok(CropPolicy::AlignedMetric {
                    window_m: e.window_m,
                })
            }
            "aligned_metric" => Err(ManifestBreach::new(
                "image_encoder.window_m",
                "must be in (0, 2] m",
            )),
            "box" if (0.0..=1.0).contains(&e.margin) => Ok(CropPolicy::Box { margin: e.margin }),
            "box" => Err(ManifestBreach::new(
                "image_encoder.margin",
                "must be in [0, 1]",
            )),
            c => Err(ManifestBreach::new(
                "image_encoder.crop",
                format!("= {c:?}; allowed \"aligned_metric\", \"box\""),
            )),
        }
    }
}
