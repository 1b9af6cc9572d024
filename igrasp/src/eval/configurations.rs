//! The configurations of an evaluation like the paper's Table III: a seeded scene of 8-10
//! catalog objects, the target the user means, and an ambiguous query about it from the
//! templates of [`sim::referring`] (its name shared with another object, its family, or a
//! function others share too). Generated from a seed, or read from a versioned file so runs
//! are comparable (`config/eval_configurations.toml`, made by
//! `tools/make_eval_configurations.sh`).

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use shm_types::PinholeCamera;
use sim::referring::{QueryKind, queries_for};
use sim::truth_grasp::truth_grasp;
use sim::{Catalog, Scene, SceneLayout};
use std::path::Path;

/// Spare opening the fingers need beyond a target's width, m (the perception's grasp margin).
const TARGET_GRASP_MARGIN_M: f64 = 0.01;

/// Gap a target keeps from every neighbour's footprint, m: room for the open fingers, so the
/// evaluation measures the dialogue rather than grasps in clutter.
const TARGET_CLEARANCE_M: f32 = 0.05;

/// Scenes tried per configuration before the generator gives up on a seed.
const SCENES_PER_CONFIGURATION: u64 = 50;

/// One trial of the evaluation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvalConfiguration {
    /// Seed of the scene ([`Scene::generate`] with the default layout).
    pub scene_seed: u64,
    /// Index of the target among the scene's objects.
    pub target: usize,
    /// What the user says.
    pub query: String,
    /// How the query refers to the target ("ambiguous category", "super category",
    /// "ambiguous function").
    pub kind: String,
    /// The target's catalog name, for the reader of the file and the progress lines.
    pub target_name: String,
}

impl EvalConfiguration {
    /// The scene of this configuration, with its target and query.
    pub fn scene(&self, catalog: &Catalog) -> Result<Scene, sim::FileError> {
        Scene::generate(catalog, &SceneLayout::default(), self.scene_seed)
            .with_intent(self.target, &self.query)
    }
}

/// A file of configurations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvalConfigurations {
    /// The seed they were generated from.
    pub seed: u64,
    /// The trials.
    pub configuration: Vec<EvalConfiguration>,
}

/// Why a configurations file was refused.
#[derive(Debug, thiserror::Error)]
pub enum ConfigurationsError {
    /// Reading or writing.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Not a configurations file, or one naming a target its scene does not have.
    #[error("{file}: {message}")]
    Invalid {
        /// The file.
        file: String,
        /// What is wrong.
        message: String,
    },
}

fn kind_name(kind: QueryKind) -> Option<&'static str> {
    match kind {
        QueryKind::AmbiguousCategory => Some("ambiguous category"),
        QueryKind::SuperCategory => Some("super category"),
        QueryKind::AmbiguousFunction => Some("ambiguous function"),
        _ => None,
    }
}

/// `n` configurations from `seed`: for scene seeds `seed * 1000 + j`, a graspable target with
/// an ambiguous query, picked with the scene's own seed; scenes without one are skipped.
pub fn generate(
    catalog: &Catalog,
    camera: &PinholeCamera,
    image_size: [u32; 2],
    n: usize,
    seed: u64,
) -> Vec<EvalConfiguration> {
    let mut out = Vec::with_capacity(n);
    let mut j = 0;
    while out.len() < n && j < n as u64 * SCENES_PER_CONFIGURATION {
        let scene_seed = seed.wrapping_mul(1000).wrapping_add(j);
        j += 1;
        let scene = Scene::generate(catalog, &SceneLayout::default(), scene_seed);
        let table = f64::from(scene.table.top_z_m);
        let candidates: Vec<(usize, String, &'static str)> = (0..scene.objects.len())
            .filter(|&t| truth_grasp(&scene.objects[t], table, TARGET_GRASP_MARGIN_M).is_some())
            .filter(|&t| clear_of_neighbours(&scene, t))
            .filter_map(|t| {
                let q = queries_for(&scene, t, camera, image_size, scene_seed).pop()?;
                Some((t, q.text, kind_name(q.kind)?))
            })
            .collect();
        if candidates.is_empty() {
            continue;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(scene_seed);
        let (target, query, kind) = candidates[rng.random_range(0..candidates.len())].clone();
        out.push(EvalConfiguration {
            scene_seed,
            target,
            query,
            kind: kind.to_owned(),
            target_name: scene.objects[target].entry.name.clone(),
        });
    }
    out
}

/// Whether every other object's footprint is at least [`TARGET_CLEARANCE_M`] from the
/// target's.
fn clear_of_neighbours(scene: &Scene, t: usize) -> bool {
    let o = &scene.objects[t];
    scene.objects.iter().enumerate().all(|(k, p)| {
        let d = glam::Vec2::from(o.position_m).distance(glam::Vec2::from(p.position_m));
        k == t || d - o.footprint_radius_m() - p.footprint_radius_m() >= TARGET_CLEARANCE_M
    })
}

/// The versioned configurations, `config/eval_configurations.toml`, built in.
pub const VERSIONED_TOML: &str = include_str!("../../../config/eval_configurations.toml");

impl EvalConfigurations {
    /// The versioned 70 ([`VERSIONED_TOML`]).
    pub fn versioned(catalog: &Catalog) -> Result<Self, ConfigurationsError> {
        Self::parse(
            "<built-in config/eval_configurations.toml>",
            VERSIONED_TOML,
            catalog,
        )
    }

    /// Reads and checks `file`: every target is an object of its scene.
    pub fn load(file: &Path, catalog: &Catalog) -> Result<Self, ConfigurationsError> {
        let name = file.display().to_string();
        let text = std::fs::read_to_string(file).map_err(|source| ConfigurationsError::Io {
            file: name.clone(),
            source,
        })?;
        Self::parse(&name, &text, catalog)
    }

    /// Parses and checks the text of a configurations file named `name`.
    pub fn parse(name: &str, text: &str, catalog: &Catalog) -> Result<Self, ConfigurationsError> {
        let name = name.to_owned();
        let parsed: Self = toml::from_str(text).map_err(|e| ConfigurationsError::Invalid {
            file: name.clone(),
            message: e.to_string(),
        })?;
        for (k, c) in parsed.configuration.iter().enumerate() {
            c.scene(catalog).map_err(|e| ConfigurationsError::Invalid {
                file: name.clone(),
                message: format!("configuration[{k}] (scene seed {}): {e}", c.scene_seed),
            })?;
        }
        Ok(parsed)
    }

    /// Writes the file with a header saying how it was made.
    pub fn save(&self, file: &Path) -> Result<(), ConfigurationsError> {
        let body = toml::to_string(self).map_err(|e| ConfigurationsError::Invalid {
            file: file.display().to_string(),
            message: e.to_string(),
        })?;
        let text = format!(
            "# Evaluation configurations (Table III style), generated by\n\
             # `igrasp eval --write-configurations FILE --configs {} --seed {}`.\n\
             # Versioned so that runs of every method are comparable; regenerate with\n\
             # tools/make_eval_configurations.sh.\n\n{body}",
            self.configuration.len(),
            self.seed
        );
        std::fs::write(file, text).map_err(|source| ConfigurationsError::Io {
            file: file.display().to_string(),
            source,
        })
    }
}
