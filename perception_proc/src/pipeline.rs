//! The perception stage: one RGB-D frame and the query in, one [`GroundingResult`] out. It does
//! no I/O, so the process, the tests, `igrasp perception-eval` and the benchmarks run the same
//! code. The latest frame's evidence is kept, so a new query is grounded at once
//! ([`Perception::reground`]) without waiting for the next frame.

use crate::features::{self, HISTOGRAM_BINS};
use crate::grasp::{GraspPlanner, GraspVerdict};
use crate::grounding::{self, ObjectEvidence, ParsedQuery, PartScores, Phrase, SimilarityKind};
use crate::models::{ModelError, ModelSet};
use crate::objectness::{Cluster, Objectness, ObjectnessConfig, axis_angle_rad};
use igrasp_config::Config;
use shm_types::vocabulary::{self, COLORS, N_COLORS};
use shm_types::{
    CameraFrameHeader, FrameView, GraspStatus, GroundingResult, MAX_OBJECTS, ObjectGrounding, Pose,
};
use std::time::Instant;

/// How long each stage of the last frame took, ns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StageTimes {
    /// Table plane and clusters.
    pub objectness_ns: u64,
    /// Colour probabilities and image embeddings (features and both models).
    pub attributes_ns: u64,
    /// Text encoding and the grounding parts.
    pub grounding_ns: u64,
    /// Grasp poses.
    pub grasps_ns: u64,
}

impl StageTimes {
    /// Frame to grounding, ns.
    pub fn total_ns(&self) -> u64 {
        self.objectness_ns + self.attributes_ns + self.grounding_ns + self.grasps_ns
    }
}

/// Largest distance between an object's centroids in consecutive frames for it to keep its id, m.
const TRACK_RADIUS_M: f64 = 0.03;

/// The latest frame's objects, kept for regrounding.
#[derive(Debug, Default)]
struct FrameEvidence {
    seq: u64,
    image_size_px: [u32; 2],
    objects: Vec<ObjectGrounding>,
    evidence: Vec<ObjectEvidence>,
    /// Image embeddings, objects x D.
    embeddings: Vec<f32>,
}

/// The stage.
pub struct Perception {
    objectness: Objectness,
    grasps: GraspPlanner,
    models: ModelSet,
    similarity: SimilarityKind,
    location_lambda: f64,
    histograms: Vec<f32>,
    crops: Vec<f32>,
    colors: Vec<f32>,
    text: Vec<f32>,
    scores: Vec<f64>,
    part: Vec<f64>,
    frame: FrameEvidence,
    next_id: u64,
    times: StageTimes,
    /// The camera's pose in the base frame, from the configuration (never from a frame).
    camera_in_base: Pose,
}

impl Perception {
    /// A stage with the `[perception]` and `[planner]` settings of `config` and loaded `models`.
    pub fn new(config: &Config, models: ModelSet) -> Self {
        let p = &config.perception;
        let similarity = match models.manifest.similarity.kind.as_str() {
            "cosine" => SimilarityKind::Cosine {
                temperature: models.manifest.similarity.temperature,
            },
            _ => SimilarityKind::Dot,
        };
        Self {
            objectness: Objectness::new(ObjectnessConfig::from_config(p)),
            // The controller refuses anything closer than its collision margin: perception's
            // clearances are never smaller, so a grasp it calls free is one the controller runs.
            grasps: GraspPlanner {
                clearance_m: p.grasp_clearance_m.max(config.workspace.collision_margin_m),
                table_clearance_m: p.grasp_clearance_m.max(config.workspace.collision_margin_m),
                table_floor_z_m: config.workspace.table_top_z_m,
                margin_m: p.grasp_margin_m,
            },
            models,
            similarity,
            location_lambda: config.planner.location_lambda,
            histograms: Vec::new(),
            crops: Vec::new(),
            colors: Vec::new(),
            text: Vec::new(),
            scores: Vec::new(),
            part: Vec::new(),
            frame: FrameEvidence::default(),
            next_id: 1,
            times: StageTimes::default(),
            camera_in_base: configured_camera(config),
        }
    }

    /// Loads the models named by `config` and builds the stage.
    pub fn from_config(config: &Config) -> Result<Self, ModelError> {
        let p = &config.perception;
        Ok(Self::new(
            config,
            ModelSet::load(&p.models_dir, &p.onnxruntime_library)?,
        ))
    }

    /// The models.
    pub fn models(&self) -> &ModelSet {
        &self.models
    }

    /// The objectness stage (its label image and plane, for evaluation).
    pub fn objectness(&self) -> &Objectness {
        &self.objectness
    }

    /// Stage times of the last [`Self::process`].
    pub fn times(&self) -> StageTimes {
        self.times
    }

    /// Why `header`'s frame is not to be perceived: its camera pose is not the configured one
    /// (the extrinsics this host's configuration gives are the ones objects are placed with).
    pub fn refuses(&self, header: &CameraFrameHeader) -> Option<String> {
        Pose::extrinsics_mismatch(&header.camera_in_base, &self.camera_in_base)
            .map(|why| format!("frame {}: {why}", header.seq))
    }

    /// Perceives `frame` and grounds `query` on it into `out` (frame seq, image size, objects;
    /// `out`'s query id and trail are the caller's), placing the objects with the configured
    /// camera pose. A frame with no table in it gives no objects.
    pub fn process(
        &mut self,
        frame: &FrameView<'_>,
        query: &str,
        out: &mut GroundingResult,
    ) -> Result<(), ModelError> {
        let t0 = Instant::now();
        self.objectness.process(frame, &self.camera_in_base);
        let t1 = Instant::now();
        self.describe(frame)?;
        let t2 = Instant::now();
        self.grasp_all();
        let t3 = Instant::now();
        self.ground(query, out)?;
        let t4 = Instant::now();
        let ns = |a: Instant, b: Instant| b.duration_since(a).as_nanos() as u64;
        self.times = StageTimes {
            objectness_ns: ns(t0, t1),
            attributes_ns: ns(t1, t2),
            grasps_ns: ns(t2, t3),
            grounding_ns: ns(t3, t4),
        };
        Ok(())
    }

    /// Grounds `query` on the latest frame's objects into `out`; `false` before any frame.
    pub fn reground(&mut self, query: &str, out: &mut GroundingResult) -> Result<bool, ModelError> {
        if !self.has_frame() {
            return Ok(false);
        }
        self.ground(query, out)?;
        Ok(true)
    }

    /// Whether a frame has been perceived, so [`Self::reground`] has objects to score.
    pub fn has_frame(&self) -> bool {
        self.frame.image_size_px != [0, 0]
    }

    /// Objects, colours and image embeddings of the clusters just found.
    fn describe(&mut self, frame: &FrameView<'_>) -> Result<(), ModelError> {
        let h = frame.header;
        let clusters =
            &self.objectness.clusters()[..self.objectness.clusters().len().min(MAX_OBJECTS)];
        let labels = self.objectness.labels();
        let n = clusters.len();
        let s = self.models.manifest.image_encoder.crop_px;
        let (mean, std) = (
            self.models.manifest.image_encoder.mean,
            self.models.manifest.image_encoder.std,
        );
        self.histograms.resize(n * HISTOGRAM_BINS, 0.0);
        self.crops.resize(n * 3 * s * s, 0.0);
        for (k, c) in clusters.iter().enumerate() {
            let hist: &mut [f32; HISTOGRAM_BINS] = (&mut self.histograms
                [k * HISTOGRAM_BINS..(k + 1) * HISTOGRAM_BINS])
                .try_into()
                .expect("histogram slice");
            features::color_histogram(frame, labels, c, hist);
            let crop = &mut self.crops[k * 3 * s * s..(k + 1) * 3 * s * s];
            features::crop(frame, labels, c, self.models.crop, h.intrinsics.fx, s, crop);
            for (ch, plane) in crop.chunks_exact_mut(s * s).enumerate() {
                plane
                    .iter_mut()
                    .for_each(|v| *v = (*v - mean[ch]) / std[ch]);
            }
        }
        let previous = std::mem::take(&mut self.frame.objects);
        self.frame.objects.clear();
        self.frame.evidence.clear();
        self.frame.embeddings.clear();
        self.frame.seq = h.seq;
        self.frame.image_size_px = [h.width, h.height];
        if n == 0 {
            return Ok(());
        }
        self.models.colors(&self.histograms, n, &mut self.colors)?;
        let mut embeddings = std::mem::take(&mut self.frame.embeddings);
        self.models.encode_images(&self.crops, n, &mut embeddings)?;
        self.frame.embeddings = embeddings;
        let (w, ht) = (f64::from(h.width), f64::from(h.height));
        for (k, c) in clusters.iter().enumerate() {
            let mut color_prob = [0.0; N_COLORS];
            for (p, v) in color_prob
                .iter_mut()
                .zip(&self.colors[k * N_COLORS..(k + 1) * N_COLORS])
            {
                *p = f64::from(*v).clamp(0.0, 1.0);
            }
            let location_prob = vocabulary::location_distribution(
                c.centre_px[0] / w,
                c.centre_px[1] / ht,
                self.location_lambda,
            );
            let id = track(&previous, &self.frame.objects, c).unwrap_or_else(|| {
                self.next_id += 1;
                self.next_id - 1
            });
            let yaw = axis_angle_rad(c.yaw_rad());
            self.frame.objects.push(ObjectGrounding {
                id,
                bbox_px: c.bbox_px,
                centre_px: c.centre_px,
                centroid_in_base_m: c.centroid_in_base_m,
                extent_m: c.extent_m,
                yaw_rad: yaw,
                grasp_in_base: Pose::IDENTITY,
                grasp_width_m: 0.0,
                grasp_status: GraspStatus::Blocked as u32,
                reserved: 0,
                target_score: 1.0,
                color_prob,
                location_prob,
            });
            self.frame.evidence.push(ObjectEvidence {
                color_prob,
                location_prob,
                centre_px: c.centre_px,
                centroid_in_base_m: c.centroid_in_base_m,
            });
        }
        Ok(())
    }

    fn grasp_all(&mut self) {
        let Some(plane) = self.objectness.plane() else {
            return;
        };
        let clusters: &[Cluster] = self.objectness.clusters();
        // Every cluster is an obstacle, also those beyond the objects reported.
        for (k, object) in self.frame.objects.iter_mut().enumerate() {
            let g = self.grasps.plan(clusters, k, &plane);
            object.grasp_in_base = g.tcp_in_base;
            object.grasp_width_m = g.width_m;
            object.grasp_status = match g.verdict {
                GraspVerdict::Graspable => GraspStatus::Graspable,
                GraspVerdict::TooWide => GraspStatus::TooWide,
                GraspVerdict::Blocked => GraspStatus::Blocked,
                GraspVerdict::TooFlat => GraspStatus::TooFlat,
            } as u32;
        }
    }

    /// Scores the latest objects for `query` and writes them to `out`.
    fn ground(&mut self, query: &str, out: &mut GroundingResult) -> Result<(), ModelError> {
        out.camera_in_base = self.camera_in_base;
        let mut q = ParsedQuery::parse(query);
        // "give me the orange": a colour word alone is the subject when a model knows it.
        if let Some(k) = q.target.noun_color
            && self.models.tokenizer.knows_any(&[COLORS[k]])
            && matches!(self.models.tokenizer, crate::models::Tokenizer::Words(_))
        {
            // The colour evidence stays: an orange is orange too.
            q.target.subject.push(COLORS[k].to_owned());
        }
        let n = self.frame.objects.len();
        let mut parts = PartScores::default();
        if n > 0 {
            parts.subject = self.phrase_subject(&q.target)?;
            if q.target.has_color() {
                parts.color = Some(
                    self.frame
                        .evidence
                        .iter()
                        .map(|e| grounding::color_score(&q.target.colors, e))
                        .collect(),
                );
            }
            if q.location.is_some() {
                parts.location = Some(
                    self.frame
                        .evidence
                        .iter()
                        .map(|e| grounding::location_score(&q.location, e))
                        .collect(),
                );
            }
            if let Some((relation, anchor)) = &q.relation {
                let subject = self.phrase_subject(anchor)?;
                if subject.is_some() || anchor.has_color() {
                    let ev = &self.frame.evidence;
                    let anchor_score: Vec<f64> = (0..n)
                        .map(|k| {
                            subject.as_ref().map_or(1.0, |s| s[k])
                                * if anchor.has_color() {
                                    grounding::color_score(&anchor.colors, &ev[k])
                                } else {
                                    1.0
                                }
                        })
                        .collect();
                    parts.relation = Some(
                        (0..n)
                            .map(|x| {
                                (0..n)
                                    .filter(|y| *y != x)
                                    .map(|y| {
                                        anchor_score[y]
                                            * grounding::relation_kernel(*relation, &ev[x], &ev[y])
                                    })
                                    .fold(0.0, f64::max)
                            })
                            .collect(),
                    );
                }
            }
        }
        grounding::combine(&parts, n, &mut self.scores);
        out.n_objects = 0;
        out.frame_seq = self.frame.seq;
        out.image_size_px = self.frame.image_size_px;
        for (object, score) in self.frame.objects.iter().zip(&self.scores) {
            out.push(ObjectGrounding {
                target_score: *score,
                ..*object
            });
        }
        Ok(())
    }

    /// Subject scores of every object for `phrase`, or `None` when no subject word is known.
    fn phrase_subject(&mut self, phrase: &Phrase) -> Result<Option<Vec<f64>>, ModelError> {
        let words: Vec<&str> = phrase.subject.iter().map(String::as_str).collect();
        if !self.models.tokenizer.knows_any(&words) {
            return Ok(None);
        }
        self.models.encode_text(&words, &mut self.text)?;
        grounding::subject_scores(
            self.similarity,
            &self.frame.embeddings,
            &self.text,
            &mut self.part,
        );
        Ok(Some(self.part.clone()))
    }
}

/// The id of the previous frame's object nearest `c`, if within [`TRACK_RADIUS_M`] and not
/// already taken by an object of this frame.
fn track(previous: &[ObjectGrounding], taken: &[ObjectGrounding], c: &Cluster) -> Option<u64> {
    let d = |o: &ObjectGrounding| {
        let (a, b) = (o.centroid_in_base_m, c.centroid_in_base_m);
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    };
    previous
        .iter()
        .filter(|o| d(o) < TRACK_RADIUS_M && taken.iter().all(|t| t.id != o.id))
        .min_by(|a, b| d(a).total_cmp(&d(b)))
        .map(|o| o.id)
}

/// The camera's pose in the base frame that `config` gives.
pub fn configured_camera(config: &Config) -> Pose {
    let c = &config.camera.camera_in_base;
    Pose {
        translation_m: c.translation_m,
        rotation_xyzw: c.rotation_xyzw,
    }
}
