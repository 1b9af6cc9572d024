//! The grounding score s(x | q) of every object, modular like MAttNet: a subject part (the
//! models' image and text embeddings), a colour part, a location part and a relation part,
//! each a probability-like score in [0, 1], combined over the parts the query contains.
//!
//! A part that is absent (no colour word, say) does not weigh in; a query with no part at all
//! ("give me that") scores every object 1: the paper's "no prior", a uniform belief. Words no
//! model knows are dropped, so "the zebra" is no prior rather than an error.

pub mod query;

pub use query::{GridRef, ParsedQuery, Phrase, Relation};

use shm_types::vocabulary::{N_COLORS, N_LOCATIONS};

/// Floor of each part's score before the product: a part the perception got wrong lowers an
/// object's prior a hundredfold instead of ruling it out, so the dialogue can still reach it.
pub const PART_FLOOR: f64 = 0.01;

/// Spread of "near" in the table plane, m.
const NEAR_SIGMA_M: f64 = 0.12;
/// Scale of the image-side relations (left of, behind...), pixels.
const SIDE_SCALE_PX: f64 = 20.0;
/// Spread of the image-side relations' proximity, m.
const SIDE_SIGMA_M: f64 = 0.25;

/// What grounding knows of one object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectEvidence {
    /// Colour probabilities, [`shm_types::COLORS`] order, each in [0, 1].
    pub color_prob: [f64; N_COLORS],
    /// Location probabilities, [`shm_types::LOCATIONS`] order.
    pub location_prob: [f64; N_LOCATIONS],
    /// Image position (u, v), pixels.
    pub centre_px: [f64; 2],
    /// Centroid, base frame, m.
    pub centroid_in_base_m: [f64; 3],
}

/// How embeddings compare (from the manifest).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SimilarityKind {
    /// Dot product, already in [0, 1].
    Dot,
    /// Cosine similarity, softmax over the objects at this temperature.
    Cosine {
        /// Temperature.
        temperature: f64,
    },
}

/// The scores of each part, for one query on one frame (diagnostics and tests).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PartScores {
    /// Subject, per object, when the query has one the text encoder knows.
    pub subject: Option<Vec<f64>>,
    /// Colour.
    pub color: Option<Vec<f64>>,
    /// Location.
    pub location: Option<Vec<f64>>,
    /// Relation.
    pub relation: Option<Vec<f64>>,
}

/// Subject similarity of each of the `n` image embeddings (n x d, row-major) to `text` (d).
pub fn subject_scores(kind: SimilarityKind, images: &[f32], text: &[f32], out: &mut Vec<f64>) {
    let d = text.len();
    out.clear();
    if d == 0 {
        return;
    }
    let dot = |a: &[f32], b: &[f32]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| f64::from(*x) * f64::from(*y))
            .sum::<f64>()
    };
    for row in images.chunks_exact(d) {
        out.push(match kind {
            SimilarityKind::Dot => dot(row, text).clamp(0.0, 1.0),
            SimilarityKind::Cosine { .. } => {
                let norm = (dot(row, row) * dot(text, text)).sqrt();
                if norm > 0.0 {
                    dot(row, text) / norm
                } else {
                    0.0
                }
            }
        });
    }
    if let SimilarityKind::Cosine { temperature } = kind {
        let max = out.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let sum: f64 = out
            .iter_mut()
            .map(|s| {
                *s = ((*s - max) / temperature).exp();
                *s
            })
            .sum();
        out.iter_mut().for_each(|s| *s /= sum);
        // A softmax over objects sums to 1; rescale so the best is 1 like a probability.
        let best = out.iter().copied().fold(0.0, f64::max);
        if best > 0.0 {
            out.iter_mut().for_each(|s| *s /= best);
        }
    }
}

/// The colour score: the largest probability among the colours named.
pub fn color_score(colors: &query::ColorSet, e: &ObjectEvidence) -> f64 {
    (0..N_COLORS)
        .filter(|&k| colors[k])
        .map(|k| e.color_prob[k])
        .fold(0.0, f64::max)
}

/// The location score: the probability mass of the cells named.
pub fn location_score(at: &GridRef, e: &ObjectEvidence) -> f64 {
    (0..N_LOCATIONS)
        .filter(|&k| at.contains(k))
        .map(|k| e.location_prob[k])
        .sum::<f64>()
        .clamp(0.0, 1.0)
}

/// How well `target` stands in `relation` to `anchor`, in [0, 1].
pub fn relation_kernel(
    relation: Relation,
    target: &ObjectEvidence,
    anchor: &ObjectEvidence,
) -> f64 {
    let (t, a) = (target.centroid_in_base_m, anchor.centroid_in_base_m);
    let d2 = (t[0] - a[0]).powi(2) + (t[1] - a[1]).powi(2);
    let sigmoid = |x: f64| 1.0 / (1.0 + (-x).exp());
    let side = |delta_px: f64| {
        sigmoid(delta_px / SIDE_SCALE_PX) * (-d2 / (2.0 * SIDE_SIGMA_M * SIDE_SIGMA_M)).exp()
    };
    let (tu, tv) = (target.centre_px[0], target.centre_px[1]);
    let (au, av) = (anchor.centre_px[0], anchor.centre_px[1]);
    match relation {
        Relation::Near => (-d2 / (2.0 * NEAR_SIGMA_M * NEAR_SIGMA_M)).exp(),
        Relation::LeftOf => side(au - tu),
        Relation::RightOf => side(tu - au),
        // Further from the camera is higher in the image.
        Relation::Behind => side(av - tv),
        Relation::InFrontOf => side(tv - av),
    }
}

/// Combines the parts present into s(x | q) for every object: the product of the floored part
/// scores; 1 for every object when no part is present.
pub fn combine(parts: &PartScores, n: usize, out: &mut Vec<f64>) {
    out.clear();
    out.resize(n, 1.0);
    for part in [
        &parts.subject,
        &parts.color,
        &parts.location,
        &parts.relation,
    ]
    .into_iter()
    .flatten()
    {
        for (s, p) in out.iter_mut().zip(part) {
            *s *= PART_FLOOR + (1.0 - PART_FLOOR) * p.clamp(0.0, 1.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn evidence(color: usize, u: f64, x: f64, y: f64) -> ObjectEvidence {
        let mut color_prob = [0.02; N_COLORS];
        color_prob[color] = 0.95;
        ObjectEvidence {
            color_prob,
            location_prob: shm_types::vocabulary::location_distribution(u / 640.0, 0.5, 10.0),
            centre_px: [u, 240.0],
            centroid_in_base_m: [x, y, 0.04],
        }
    }

    #[test]
    fn parts_multiply_and_an_empty_query_is_no_prior() {
        let mut out = Vec::new();
        combine(&PartScores::default(), 3, &mut out);
        assert_eq!(out, vec![1.0; 3]);
        let parts = PartScores {
            subject: Some(vec![1.0, 1.0, 0.0]),
            color: Some(vec![0.9, 0.1, 0.9]),
            ..Default::default()
        };
        combine(&parts, 3, &mut out);
        assert!(
            out[0] > out[1] && out[1] > out[2] && out[2] > 0.0,
            "{out:?}"
        );
    }

    #[test]
    fn colour_location_and_relations_score_the_right_object() {
        let red_left = evidence(2, 80.0, 0.5, -0.3);
        let green_right = evidence(4, 560.0, 0.5, 0.3);
        let mut red = [false; N_COLORS];
        red[2] = true;
        assert!(color_score(&red, &red_left) > 0.9 && color_score(&red, &green_right) < 0.1);
        let left = GridRef {
            row: None,
            col: Some(0),
        };
        assert!(
            location_score(&left, &red_left) > 0.8 && location_score(&left, &green_right) < 0.1
        );
        let bowl = evidence(0, 200.0, 0.5, -0.2);
        assert!(relation_kernel(Relation::Near, &red_left, &bowl) > 0.6);
        assert!(relation_kernel(Relation::Near, &green_right, &bowl) < 0.1);
        assert!(relation_kernel(Relation::LeftOf, &red_left, &bowl) > 0.9);
        assert!(relation_kernel(Relation::RightOf, &red_left, &bowl) < 0.01);
    }

    #[test]
    fn cosine_similarity_is_a_softmax_scaled_to_the_best() {
        let images = [1.0f32, 0.0, 0.0, 1.0, 0.7, 0.7];
        let mut out = Vec::new();
        subject_scores(
            SimilarityKind::Cosine { temperature: 0.05 },
            &images,
            &[1.0, 0.0],
            &mut out,
        );
        assert_eq!(out[0], 1.0);
        assert!(out[2] < 0.01 && out[1] < out[2], "{out:?}");
        subject_scores(SimilarityKind::Dot, &images, &[1.0, 0.0], &mut out);
        assert_eq!(out, vec![1.0, 0.0, 0.699999988079071]);
    }
}
