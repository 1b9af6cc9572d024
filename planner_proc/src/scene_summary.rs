//! A human-readable summary of a grounding result.

use shm_types::{COLORS, GroundingResult, LOCATIONS};
use std::fmt;

/// A human-readable summary of a grounding result: each object's most likely colour and location.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneSummary {
    /// (object id, colour word, location word, target score) per object.
    pub objects: Vec<(u64, &'static str, &'static str, f64)>,
}

impl SceneSummary {
    /// Summarises `g`.
    pub fn of(g: &GroundingResult) -> Self {
        let top = |p: &[f64]| {
            (0..p.len())
                .max_by(|&a, &b| p[a].total_cmp(&p[b]))
                .unwrap_or(0)
        };
        let objects = g
            .objects()
            .iter()
            .map(|o| {
                (
                    o.id,
                    COLORS[top(&o.color_prob)],
                    LOCATIONS[top(&o.location_prob)],
                    o.target_score,
                )
            })
            .collect();
        Self { objects }
    }
}

impl fmt::Display for SceneSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, (id, colour, location, score)) in self.objects.iter().enumerate() {
            if i > 0 {
                f.write_str("; ")?;
            }
            write!(f, "#{id} {colour} at {location} (s = {score:.2})")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shm_types::ObjectGrounding;

    #[test]
    fn summary_names_the_most_likely_values() {
        let mut g = GroundingResult::default();
        let mut o = ObjectGrounding {
            id: 4,
            target_score: 0.5,
            ..Default::default()
        };
        o.color_prob[2] = 0.9;
        o.location_prob[8] = 0.7;
        g.push(o);
        assert_eq!(
            SceneSummary::of(&g).to_string(),
            "#4 red at bottom-right (s = 0.50)"
        );
    }
}
