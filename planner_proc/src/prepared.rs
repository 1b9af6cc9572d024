//! An episode turned into what the planners and the simulated user need: the observation model
//! of its objects, the initial belief, and the target's true answers.

use crate::belief::Belief;
use crate::episode::Episode;
use crate::model::{AttributeTable, MAX_ATTRIBUTES, ObservationModel};
use igrasp_config::PlannerConfig;
use shm_types::vocabulary::location_distribution;
use shm_types::{COLORS, LOCATIONS};

/// Why a planner configuration cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("planner.attributes[{index}] ({name}): {why}")]
pub struct AttributeSetError {
    /// Position in the list.
    pub index: usize,
    /// Attribute name.
    pub name: String,
    /// What is wrong.
    pub why: String,
}

/// Checks that "color" and "location", if listed, keep the wire vocabularies, and returns their
/// positions in the list.
pub fn colour_location_indices(
    config: &PlannerConfig,
) -> Result<(Option<usize>, Option<usize>), AttributeSetError> {
    let mut found = (None, None);
    for (index, a) in config.attributes.iter().enumerate() {
        let (slot, vocabulary): (&mut Option<usize>, &[&str]) = match a.name.as_str() {
            "color" => (&mut found.0, &COLORS),
            "location" => (&mut found.1, &LOCATIONS),
            _ => continue,
        };
        if a.values
            .iter()
            .map(String::as_str)
            .ne(vocabulary.iter().copied())
        {
            return Err(AttributeSetError {
                index,
                name: a.name.clone(),
                why: format!("values must be {vocabulary:?}"),
            });
        }
        *slot = Some(index);
    }
    Ok(found)
}

/// An episode ready to be played.
#[derive(Debug, Clone)]
pub struct PreparedEpisode {
    /// The observation model of its objects.
    pub model: ObservationModel,
    /// b0 from the scores.
    pub initial_belief: Belief,
    /// The user's target.
    pub target: usize,
    /// The target's true value of each attribute of the model.
    pub truth: [usize; MAX_ATTRIBUTES],
    /// `describe_fits[i]`: whether "the <top colour of i> one at the <top location of i>"
    /// describes the target (its true colour and location).
    pub describe_fits: Vec<bool>,
}

impl PreparedEpisode {
    /// Builds the model with the attribute list and noise of `config`.
    pub fn new(episode: &Episode, config: &PlannerConfig) -> Result<Self, AttributeSetError> {
        let (colour, location) = colour_location_indices(config)?;
        let n = episode.objects.len();
        let eps = config.attribute_noise;
        let mut tables = Vec::with_capacity(config.attributes.len());
        let target = &episode.objects[episode.target];
        let mut truth = [0; MAX_ATTRIBUTES];
        for (a, attribute) in config.attributes.iter().enumerate().take(MAX_ATTRIBUTES) {
            let mut table = AttributeTable::new(attribute.values.len());
            for (x, o) in episode.objects.iter().enumerate() {
                if Some(a) == colour {
                    table.set_row(x, &o.color, eps);
                } else if Some(a) == location {
                    table.set_row(
                        x,
                        &location_distribution(o.center[0], o.center[1], config.location_lambda),
                        eps,
                    );
                } else {
                    let extra = o.extra.iter().find(|e| e.name == attribute.name);
                    table.set_row(x, extra.map_or(&[][..], |e| &e.row), eps);
                }
            }
            truth[a] = if Some(a) == colour {
                target.true_color
            } else if Some(a) == location {
                target.true_location
            } else {
                target
                    .extra
                    .iter()
                    .find(|e| e.name == attribute.name)
                    .map_or(0, |e| e.truth)
            };
            tables.push(table);
        }
        let colour_location = colour.zip(location);
        let model =
            ObservationModel::new(n, &tables, config.point_yes_probability, colour_location);
        let describe_fits = (0..n)
            .map(|i| match colour_location {
                Some((c, l)) => {
                    tables[c].top_value(i) == target.true_color
                        && tables[l].top_value(i) == target.true_location
                }
                None => i == episode.target,
            })
            .collect();
        let scores: Vec<f64> = episode.objects.iter().map(|o| o.score).collect();
        Ok(Self {
            model,
            initial_belief: Belief::from_scores(&scores),
            target: episode.target,
            truth,
            describe_fits,
        })
    }
}
