//! The grounding backend's models, run by ONNX Runtime through `ort` (docs/perception.md: the ONNX contract).
//!
//! A backend is a folder with `manifest.toml`: a colour classifier (histogram -> colour
//! probabilities), an image encoder (object crops -> embeddings), a text encoder (token ids ->
//! embedding) and the tokenizer's vocabulary. Every file's SHA-256 is checked on load, and every
//! model's input and output against the contract, so a wrong or corrupt model is refused by
//! name before the first frame.

mod clip_tokenizer;
mod manifest;
mod onnx_model;
pub mod runtime;
mod tokenizer;

pub use clip_tokenizer::ClipTokenizer;
pub use manifest::{
    CONTRACT, ImageEncoderSpec, Manifest, ManifestBreach, ModelFile, Similarity, TextEncoderSpec,
};
pub use onnx_model::{OnnxModel, TensorSpec, read_checked};
pub use tokenizer::{TokenizerError, WordTokenizer};

/// A backend's tokenizer.
#[derive(Debug, Clone, PartialEq)]
pub enum Tokenizer {
    /// Catalog words and phrases.
    Words(WordTokenizer),
    /// CLIP's BPE, with the prompt the phrase is put in.
    Clip(Box<ClipTokenizer>, String),
}

impl Tokenizer {
    /// Whether the text encoder can say anything about `words`: some word in the vocabulary
    /// (words) or any word at all (BPE spells everything).
    pub fn knows_any(&self, words: &[&str]) -> bool {
        match self {
            Tokenizer::Words(t) => t.encode(words, &mut [0]) > 0,
            Tokenizer::Clip(..) => !words.is_empty(),
        }
    }

    /// Token ids of `words` into `out` (padded with 0).
    pub fn encode(&self, words: &[&str], out: &mut [i64]) -> usize {
        match self {
            Tokenizer::Words(t) => t.encode(words, out),
            Tokenizer::Clip(t, prompt) => t.encode(&prompt.replace("{}", &words.join(" ")), out),
        }
    }
}

use crate::features::{CropPolicy, HISTOGRAM_BINS};
use ort::value::TensorElementType;
use shm_types::N_COLORS;
use std::path::{Path, PathBuf};

/// Why a backend could not be loaded or run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// ONNX Runtime's library is missing or would not load.
    #[error(transparent)]
    Runtime(#[from] runtime::RuntimeError),
    /// A file could not be read.
    #[error("{file}: cannot read: {message}")]
    Read {
        /// The file.
        file: PathBuf,
        /// Why.
        message: String,
    },
    /// The manifest is malformed or breaks the contract.
    #[error("{file}: {message}")]
    Manifest {
        /// The manifest.
        file: PathBuf,
        /// What is wrong, naming the key.
        message: String,
    },
    /// A file is not the one the manifest names.
    #[error("{file}: SHA-256 is {actual}, the manifest says {expected}: corrupt or replaced")]
    Hash {
        /// The file.
        file: PathBuf,
        /// The manifest's digest.
        expected: String,
        /// The file's.
        actual: String,
    },
    /// ONNX Runtime refused the model.
    #[error("{file}: not a loadable ONNX model: {message}")]
    Load {
        /// The model.
        file: PathBuf,
        /// ONNX Runtime's message.
        message: String,
    },
    /// The model's inputs or outputs break the contract.
    #[error("{file}: {message}")]
    Contract {
        /// The model.
        file: PathBuf,
        /// What differs.
        message: String,
    },
    /// A run failed or gave output outside the contract.
    #[error("{file}: run failed: {message}")]
    Run {
        /// The model.
        file: PathBuf,
        /// Why.
        message: String,
    },
}

/// The shipped synthetic backend of the workspace this binary was built in.
pub fn shipped_models_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/synthetic")
}

/// A loaded backend.
pub struct ModelSet {
    /// Its manifest.
    pub manifest: Manifest,
    /// The image encoder's crop policy.
    pub crop: CropPolicy,
    /// The tokenizer.
    pub tokenizer: Tokenizer,
    color: OnnxModel,
    image: OnnxModel,
    text: OnnxModel,
    /// Embedding width D, shared by the image and the text encoder.
    embedding_dim: usize,
}

impl ModelSet {
    /// Loads the backend in `dir` ("" for [`shipped_models_dir`]); `runtime` is
    /// `perception.onnxruntime_library`.
    pub fn load(dir: &str, runtime: &str) -> Result<Self, ModelError> {
        let dir = if dir.is_empty() {
            shipped_models_dir()
        } else {
            PathBuf::from(dir)
        };
        let manifest = Manifest::load(&dir)?;
        let crop = manifest
            .crop_policy()
            .map_err(|breach| ModelError::Manifest {
                file: dir.join("manifest.toml"),
                message: breach.to_string(),
            })?;
        let f32s = |dims: &[Option<i64>]| TensorSpec {
            ty: TensorElementType::Float32,
            dims: dims.to_vec(),
        };
        let c = &manifest.color;
        let color = OnnxModel::load(
            &dir.join(&c.file),
            &c.sha256,
            (&c.input, f32s(&[None, Some(HISTOGRAM_BINS as i64)])),
            (&c.output, f32s(&[None, Some(N_COLORS as i64)])),
            runtime,
        )?;
        let e = &manifest.image_encoder;
        let side = Some(e.crop_px as i64);
        let image = OnnxModel::load(
            &dir.join(&e.file),
            &e.sha256,
            (&e.input, f32s(&[None, Some(3), side, side])),
            (&e.output, f32s(&[None, None])),
            runtime,
        )?;
        let t = &manifest.text_encoder;
        let text = OnnxModel::load(
            &dir.join(&t.file),
            &t.sha256,
            (
                &t.input,
                TensorSpec {
                    ty: TensorElementType::Int64,
                    dims: vec![Some(1), Some(t.max_tokens as i64)],
                },
            ),
            (&t.output, f32s(&[Some(1), None])),
            runtime,
        )?;
        let tokenizer = load_tokenizer(&dir, t)?;
        let mut set = Self {
            embedding_dim: 0,
            manifest,
            crop,
            tokenizer,
            color,
            image,
            text,
        };
        // Probe both encoders once: their widths must agree (and, for the synthetic backend,
        // equal the number of categories).
        let probe = vec![0.0f32; 3 * e_side(&set) * e_side(&set)];
        let mut out = Vec::new();
        set.image
            .run(&[1, 3, e_side(&set), e_side(&set)], &probe, 1, &mut out)?;
        let d_image = out.len();
        set.encode_text(&[], &mut out)?;
        if out.len() != d_image
            || (set.manifest.backend == "synthetic" && d_image != set.manifest.categories.len())
        {
            return Err(ModelError::Contract {
                file: dir.join(&set.manifest.image_encoder.file),
                message: format!(
                    "image embeddings have {d_image} values, text embeddings {}, categories {}",
                    out.len(),
                    set.manifest.categories.len()
                ),
            });
        }
        set.embedding_dim = d_image;
        Ok(set)
    }

    /// Embedding width D.
    pub fn embedding_dim(&self) -> usize {
        self.embedding_dim
    }

    /// Colour probabilities (n x 10, each in [0, 1]) of `n` histograms (n x 216).
    pub fn colors(
        &mut self,
        histograms: &[f32],
        n: usize,
        out: &mut Vec<f32>,
    ) -> Result<(), ModelError> {
        self.color.run(&[n, HISTOGRAM_BINS], histograms, n, out)
    }

    /// Image embeddings (n x D) of `n` crops (n x 3 x S x S, normalised by the caller).
    pub fn encode_images(
        &mut self,
        crops: &[f32],
        n: usize,
        out: &mut Vec<f32>,
    ) -> Result<(), ModelError> {
        let s = e_side(self);
        self.image.run(&[n, 3, s, s], crops, n, out)?;
        // D was fixed at load; a model whose width changes with its input breaks the contract.
        if self.embedding_dim > 0 && out.len() != n * self.embedding_dim {
            return Err(ModelError::Run {
                file: self.image.file().to_path_buf(),
                message: format!(
                    "gave {} values for {n} crops; the embedding width is {}",
                    out.len(),
                    self.embedding_dim
                ),
            });
        }
        Ok(())
    }

    /// The text embedding (D) of `words` (lower-case).
    pub fn encode_text(&mut self, words: &[&str], out: &mut Vec<f32>) -> Result<(), ModelError> {
        let mut ids = vec![0i64; self.manifest.text_encoder.max_tokens];
        self.tokenizer.encode(words, &mut ids);
        self.text.run(&[1, ids.len()], &ids, 1, out)
    }

    /// Runs the text encoder on raw token ids (golden-vector tests).
    pub fn encode_token_ids(&mut self, ids: &[i64], out: &mut Vec<f32>) -> Result<(), ModelError> {
        self.text.run(&[1, ids.len()], ids, 1, out)
    }
}

/// Reads the tokenizer's files (hash-checked) and parses them.
fn load_tokenizer(dir: &Path, t: &TextEncoderSpec) -> Result<Tokenizer, ModelError> {
    let text = |file: &str, sha: &str| -> Result<(PathBuf, String), ModelError> {
        let path = dir.join(file);
        let bytes = read_checked(&path, sha)?;
        let text = String::from_utf8(bytes).map_err(|e| ModelError::Manifest {
            file: path.clone(),
            message: format!("not UTF-8: {e}"),
        })?;
        Ok((path, text))
    };
    let (vocab_file, vocab) = text(&t.vocab, &t.vocab_sha256)?;
    let invalid = |file: PathBuf| {
        move |e: TokenizerError| ModelError::Manifest {
            file,
            message: e.to_string(),
        }
    };
    if t.tokenizer == "clip_bpe" {
        let (merges_file, merges) = text(&t.merges, &t.merges_sha256)?;
        let tokenizer = ClipTokenizer::parse(&vocab, &merges).map_err(invalid(merges_file))?;
        Ok(Tokenizer::Clip(Box::new(tokenizer), t.prompt.clone()))
    } else {
        Ok(Tokenizer::Words(
            WordTokenizer::parse(&vocab).map_err(invalid(vocab_file))?,
        ))
    }
}

fn e_side(set: &ModelSet) -> usize {
    set.manifest.image_encoder.crop_px
}
