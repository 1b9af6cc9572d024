//! `igrasp perception-eval`: seeded scenes rendered with sensor noise, the perception stage run
//! on their colour and depth alone, and the ground truth used only to score what it found.
//!
//! - Objectness: a found object matches a true one when their masks overlap with IoU >= 0.5;
//!   recall and precision count the true objects at least 3 cm wide with at least
//!   [`MIN_VISIBLE_PX`] visible pixels (found objects that match a narrower one count neither way).
//! - Colour: top-1 of the matched single-coloured objects.
//! - Grounding: top-1 of the object scored highest, over the unambiguous and the ambiguous
//!   queries of `sim::referring` (Table I's two columns).

use igrasp_config::Config;
use perception_proc::Perception;
use perception_proc::models::ModelError;
use serde_json::json;
use shm_types::{FrameView, GroundingResult, PinholeCamera};
use sim::referring::queries_for;
use sim::{Catalog, Renderer, Scene, SceneLayout, SensorNoise};

/// Fewest visible pixels for a true object to count.
pub const MIN_VISIBLE_PX: usize = 100;
/// Narrowest true object counted, m.
pub const MIN_WIDTH_M: f32 = 0.03;
/// IoU for a match.
pub const MATCH_IOU: f64 = 0.5;
/// The first seed of the models' training scenes (tools/make_grounding_models.sh); evaluated
/// scenes are seeded below it.
pub const TRAINING_SEEDS: u64 = 1 << 40;

/// What an evaluation measured.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PerceptionScores {
    /// Scenes rendered.
    pub scenes: u64,
    /// True objects counted, and how many of them were found.
    pub objects: (u64, u64),
    /// Found objects counted, and how many of them match a true one.
    pub found: (u64, u64),
    /// Matched single-coloured objects, and how many got their colour top-1.
    pub colors: (u64, u64),
    /// Unambiguous queries, and how many grounded their target top-1.
    pub unambiguous: (u64, u64),
    /// Ambiguous queries, and how many grounded their target top-1.
    pub ambiguous: (u64, u64),
    /// Frame-to-grounding time of every frame, ns.
    pub latencies_ns: Vec<u64>,
    /// Found objects by grasp status: graspable, too wide, blocked, too flat.
    pub grasps: [u64; 4],
}

fn ratio((n, k): (u64, u64)) -> f64 {
    if n == 0 { 0.0 } else { k as f64 / n as f64 }
}

impl PerceptionScores {
    /// Objectness recall.
    pub fn recall(&self) -> f64 {
        ratio(self.objects)
    }

    /// Objectness precision.
    pub fn precision(&self) -> f64 {
        ratio(self.found)
    }

    /// Colour top-1.
    pub fn color_top1(&self) -> f64 {
        ratio(self.colors)
    }

    /// Grounding top-1 on unambiguous queries.
    pub fn grounding_unambiguous(&self) -> f64 {
        ratio(self.unambiguous)
    }

    /// Grounding top-1 on ambiguous queries.
    pub fn grounding_ambiguous(&self) -> f64 {
        ratio(self.ambiguous)
    }

    /// The `p` quantile (0..1) of the latencies, ms.
    pub fn latency_ms(&self, p: f64) -> f64 {
        let mut v = self.latencies_ns.clone();
        if v.is_empty() {
            return 0.0;
        }
        v.sort_unstable();
        let k = ((v.len() - 1) as f64 * p).round() as usize;
        v[k] as f64 / 1e6
    }

    /// The last line `igrasp perception-eval --json` prints.
    pub fn to_json(&self) -> serde_json::Value {
        json!({
            "scenes": self.scenes,
            "objectness_recall": self.recall(),
            "objectness_precision": self.precision(),
            "color_top1": self.color_top1(),
            "grounding_top1_unambiguous": self.grounding_unambiguous(),
            "grounding_top1_ambiguous": self.grounding_ambiguous(),
            "unambiguous_queries": self.unambiguous.0,
            "ambiguous_queries": self.ambiguous.0,
            "grasp_status": {
                "graspable": self.grasps[0],
                "too_wide": self.grasps[1],
                "blocked": self.grasps[2],
                "too_flat": self.grasps[3],
            },
            "latency_ms_p50": self.latency_ms(0.5),
            "latency_ms_p99": self.latency_ms(0.99),
        })
    }
}

/// Why the perception could not be evaluated.
#[derive(Debug, thiserror::Error)]
pub enum PerceptionEvalError {
    /// The models.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The built-in catalog of objects.
    #[error(transparent)]
    Catalog(#[from] sim::CatalogError),
    /// A rendered frame broke the camera contract.
    #[error("a rendered frame: {0}")]
    Frame(#[from] shm_types::Rejection),
}

/// Evaluates `scenes` scenes from `seed` with the models of `config`.
pub fn evaluate(
    config: &Config,
    scenes: u64,
    seed: u64,
) -> Result<PerceptionScores, PerceptionEvalError> {
    let catalog = Catalog::builtin()?;
    let mut perception = Perception::from_config(config)?;
    let header = sim::frame_header(&config.camera);
    let camera = PinholeCamera::of(&header);
    let size = [header.width, header.height];
    let n_px = header.width as usize * header.height as usize;
    let mut payload = vec![0; header.payload_len()];
    let mut truth = vec![0u32; n_px];
    let mut g = GroundingResult::default();
    let mut scores = PerceptionScores::default();
    for s in 0..scenes {
        // Below 2^40: the models' training scenes are seeded from 2^40 up, never evaluated.
        let scene_seed = seed.wrapping_mul(1_000_003).wrapping_add(s) & (TRAINING_SEEDS - 1);
        let scene = Scene::generate(&catalog, &SceneLayout::default(), scene_seed);
        Renderer::new(&scene).render(
            &header,
            &SensorNoise::d415(scene_seed),
            &mut payload,
            Some(&mut truth),
        );
        let frame = FrameView::new(&header, &payload)?;
        perception.process(&frame, "", &mut g)?;
        scores.latencies_ns.push(perception.times().total_ns());
        scores.scenes += 1;
        // The grounding lists the clusters in the objectness stage's order.
        let objectness = perception.objectness();
        let cluster_labels: Vec<u32> = objectness.clusters().iter().map(|c| c.label).collect();
        let matched = match_objects(
            &scene,
            objectness.labels(),
            &cluster_labels,
            &truth,
            &g,
            &mut scores,
        );
        for (k, object) in g.objects().iter().enumerate() {
            scores.grasps[(object.grasp_status as usize).min(3)] += 1;
            let Some(t) = matched[k] else { continue };
            let o = &scene.objects[t];
            if o.entry.colors.len() == 1 {
                let best = argmax(&object.color_prob);
                scores.colors.0 += 1;
                scores.colors.1 += u64::from(best == o.color_index());
            }
        }
        for target in 0..scene.objects.len() {
            for q in queries_for(&scene, target, &camera, size, scene_seed ^ target as u64) {
                perception.reground(&q.text, &mut g)?;
                let scores_k: Vec<f64> = g.objects().iter().map(|o| o.target_score).collect();
                let hit = !scores_k.is_empty() && matched[argmax(&scores_k)] == Some(q.target);
                let tally = if q.kind.is_ambiguous() {
                    &mut scores.ambiguous
                } else {
                    &mut scores.unambiguous
                };
                tally.0 += 1;
                tally.1 += u64::from(hit);
            }
        }
    }
    Ok(scores)
}

/// For each found object, the true object its mask matches (IoU >= 0.5); tallies objectness.
fn match_objects(
    scene: &Scene,
    labels: &[u32],
    cluster_labels: &[u32],
    truth: &[u32],
    g: &GroundingResult,
    scores: &mut PerceptionScores,
) -> Vec<Option<usize>> {
    let n_true = scene.objects.len() + 1;
    let clusters = g.objects().len();
    // Pixel counts: true objects, found objects (by the cluster label order of `g`), overlaps.
    let mut true_px = vec![0usize; n_true];
    for t in truth {
        true_px[*t as usize] += 1;
    }
    // Label image value -> index of the found object, looked up once per pixel.
    let top = cluster_labels[..clusters]
        .iter()
        .copied()
        .max()
        .unwrap_or(0) as usize;
    let mut index_of = vec![None; top + 1];
    for (k, l) in cluster_labels[..clusters].iter().enumerate() {
        index_of[*l as usize] = Some(k);
    }
    let mut found_px = vec![0usize; clusters];
    let mut overlap = vec![0usize; clusters * n_true];
    for (l, t) in labels.iter().zip(truth) {
        if *l == 0 {
            continue;
        }
        if let Some(k) = index_of.get(*l as usize).copied().flatten() {
            found_px[k] += 1;
            overlap[k * n_true + *t as usize] += 1;
        }
    }
    let counted = |t: usize| {
        let o = &scene.objects[t - 1];
        true_px[t] >= MIN_VISIBLE_PX && o.size_m[0].min(o.size_m[1]) >= MIN_WIDTH_M
    };
    let iou = |k: usize, t: usize| {
        let i = overlap[k * n_true + t] as f64;
        i / ((found_px[k] + true_px[t]) as f64 - i)
    };
    let mut matched = vec![None; clusters];
    for (k, m) in matched.iter_mut().enumerate() {
        *m = (1..n_true).find(|&t| iou(k, t) >= MATCH_IOU).map(|t| t - 1);
    }
    for t in (1..n_true).filter(|t| counted(*t)) {
        scores.objects.0 += 1;
        scores.objects.1 += u64::from(matched.contains(&Some(t - 1)));
    }
    for (k, m) in matched.iter().enumerate() {
        // A found object that is mostly a true one too small to count counts neither way.
        let mostly = (0..n_true)
            .max_by_key(|&t| overlap[k * n_true + t])
            .unwrap_or(0);
        if (mostly > 0 && !counted(mostly)) || m.is_some_and(|t| !counted(t + 1)) {
            continue;
        }
        scores.found.0 += 1;
        scores.found.1 += u64::from(m.is_some());
    }
    matched
}

fn argmax(v: &[f64]) -> usize {
    (0..v.len())
        .max_by(|&a, &b| v[a].total_cmp(&v[b]))
        .unwrap_or(0)
}
