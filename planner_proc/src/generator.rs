//! Synthetic episodes with a chosen ambiguity of the grounding scores, shaped like MAttNet's
//! output on RefCOCO: `full` (an unambiguous query) puts the target first about 85 % of the time;
//! `category` ("the apple" among several apples) scores a few same-category objects alike, so the
//! first guess is right about a third of the time; `none` (no usable query) scores every object
//! the same, so the first guess is right 1/n of the time; `mixed` draws three category queries
//! for every two without a prior, like the paper's ambiguous query set (27 % grounding
//! accuracy).
//!
//! Colour probabilities imitate a multi-label colour head: high for the true colour, some mass on
//! one confusable colour (occasionally more than on the true one), little elsewhere.

use crate::episode::{Episode, EpisodeObject};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use shm_types::N_COLORS;
use shm_types::vocabulary::location_cell;

/// How ambiguous the grounding scores are.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Ambiguity {
    /// Every score equal: no prior.
    None,
    /// Two to four same-category objects scored alike, the rest low.
    Category,
    /// The target usually scored highest.
    Full,
    /// Three fifths category, two fifths none.
    Mixed,
}

/// What to generate.
#[derive(Debug, Clone, PartialEq)]
pub struct GeneratorConfig {
    /// Number of episodes.
    pub episodes: usize,
    /// Fewest and most objects per episode (inclusive).
    pub objects: (usize, usize),
    /// Score ambiguity.
    pub ambiguity: Ambiguity,
    /// Seed of every random choice.
    pub seed: u64,
}

fn colour_head(rng: &mut ChaCha8Rng, true_colour: usize) -> [f64; N_COLORS] {
    let mut p = [0.0; N_COLORS];
    for v in p.iter_mut() {
        *v = rng.random_range(0.0..0.08);
    }
    let confusable = (true_colour + rng.random_range(1..N_COLORS)) % N_COLORS;
    p[true_colour] = rng.random_range(0.45..0.95);
    p[confusable] = rng.random_range(0.05..0.55);
    p
}

fn object(rng: &mut ChaCha8Rng, score: f64, colour: usize) -> EpisodeObject {
    let center = [rng.random_range(0.05..0.95), rng.random_range(0.05..0.95)];
    EpisodeObject {
        score,
        color: colour_head(rng, colour),
        center,
        true_color: colour,
        true_location: location_cell(center[0], center[1]),
        extra: Vec::new(),
    }
}

fn episode(rng: &mut ChaCha8Rng, id: usize, n: usize, ambiguity: Ambiguity) -> Episode {
    let ambiguity = match ambiguity {
        // Three category queries to two without a prior: 27 % grounding accuracy, as the
        // paper's ambiguous query set.
        Ambiguity::Mixed if id % 5 < 3 => Ambiguity::Category,
        Ambiguity::Mixed => Ambiguity::None,
        other => other,
    };
    let target = rng.random_range(0..n);
    let target_colour = rng.random_range(0..N_COLORS);
    // Same-category objects (including the target) for the category kind.
    let k = rng.random_range(2..=4usize).min(n);
    let mut similar = vec![false; n];
    similar[target] = true;
    let mut marked = 1;
    while marked < k {
        let i = rng.random_range(0..n);
        if !similar[i] {
            similar[i] = true;
            marked += 1;
        }
    }
    let objects = (0..n)
        .map(|i| {
            // Same-category objects often share the target's colour, as apples do.
            let colour = if i == target || (similar[i] && rng.random_bool(0.4)) {
                target_colour
            } else {
                rng.random_range(0..N_COLORS)
            };
            let score = match ambiguity {
                Ambiguity::None | Ambiguity::Mixed => 1.0,
                Ambiguity::Category if similar[i] => rng.random_range(0.55..0.75),
                Ambiguity::Category => rng.random_range(-0.3..0.2),
                Ambiguity::Full if i == target => rng.random_range(0.45..1.0),
                Ambiguity::Full => rng.random_range(-0.4..0.62),
            };
            object(rng, score, colour)
        })
        .collect();
    Episode {
        id: format!("e{id}"),
        target,
        objects,
    }
}

/// Generates episodes; the same configuration always gives the same episodes.
pub fn generate(config: &GeneratorConfig) -> Vec<Episode> {
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let (lo, hi) = (
        config.objects.0.max(1),
        config
            .objects
            .1
            .max(config.objects.0.max(1))
            .min(shm_types::MAX_OBJECTS),
    );
    (0..config.episodes)
        .map(|id| {
            let n = rng.random_range(lo..=hi);
            episode(&mut rng, id, n, config.ambiguity)
        })
        .collect()
}

/// Fraction of episodes whose initial guess (argmax b0, lowest index on ties) is the target.
pub fn initial_accuracy(episodes: &[Episode]) -> f64 {
    let hits = episodes
        .iter()
        .filter(|e| {
            let scores: Vec<f64> = e.objects.iter().map(|o| o.score).collect();
            crate::belief::Belief::from_scores(&scores).best().0 == e.target
        })
        .count();
    hits as f64 / episodes.len().max(1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    fn accuracy(ambiguity: Ambiguity) -> f64 {
        initial_accuracy(&generate(&GeneratorConfig {
            episodes: 4000,
            objects: (8, 10),
            ambiguity,
            seed: 5,
        }))
    }

    #[test]
    fn ambiguity_levels_give_the_intended_initial_accuracy() {
        let full = accuracy(Ambiguity::Full);
        assert!((0.80..=0.90).contains(&full), "full {full}");
        let category = accuracy(Ambiguity::Category);
        assert!((0.25..=0.45).contains(&category), "category {category}");
        let none = accuracy(Ambiguity::None);
        assert!(
            (0.08..=0.14).contains(&none),
            "none {none} (1/n for n in 8..10)"
        );
        let mixed = accuracy(Ambiguity::Mixed);
        assert!((0.25..=0.30).contains(&mixed), "mixed {mixed}");
    }

    #[test]
    fn generation_is_deterministic_and_in_range() {
        let c = GeneratorConfig {
            episodes: 50,
            objects: (8, 10),
            ambiguity: Ambiguity::Category,
            seed: 9,
        };
        let a = generate(&c);
        assert_eq!(a, generate(&c));
        assert_ne!(
            a,
            generate(&GeneratorConfig {
                seed: 10,
                ..c.clone()
            })
        );
        for e in &a {
            assert!((8..=10).contains(&e.objects.len()) && e.target < e.objects.len());
            assert!(
                e.objects
                    .iter()
                    .all(|o| o.color.iter().all(|p| (0.0..=1.0).contains(p)))
            );
        }
        let none = generate(&GeneratorConfig {
            ambiguity: Ambiguity::None,
            ..c
        });
        assert!(
            none.iter()
                .all(|e| e.objects.iter().all(|o| o.score == 1.0)),
            "none: all scores equal"
        );
    }
}
