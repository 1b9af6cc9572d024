//! The simulated user: knows its target, answers the robot's questions in words a person would
//! use ("it's the red one", "nope", "top left", "yes that's it"), truthfully with probability
//! `reliability`, otherwise with a uniformly random other answer; and now and then answers with
//! a fresh description of the target instead ("the apple next to the bowl").
//!
//! The user speaks from behind the camera, facing the robot: its left and right are the image's,
//! "near me" the image's bottom (the convention of the planner's answer parser).

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use shm_types::{
    Attribute, COLORS, DialogueAnswer, DialogueQuestion, GroundingResult, MotionKind,
    MotionRequest, PinholeCamera, QuestionKind, SceneTruth, Text, TrueObject, WireCode, vocabulary,
};

/// What the user knows about the target.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TargetTruth {
    /// Index of the target's colour in [`shm_types::COLORS`].
    pub color: usize,
    /// Index of the target's location cell in [`shm_types::LOCATIONS`].
    pub location: usize,
    /// How the user may describe the target afresh ("the green apple", "the apple next to the
    /// bowl"); empty for a user who never does.
    pub descriptions: Vec<String>,
}

impl TargetTruth {
    /// A target with `color` and `location` and no fresh descriptions.
    pub fn new(color: usize, location: usize) -> Self {
        Self {
            color,
            location,
            descriptions: Vec::new(),
        }
    }

    /// The true value of `attribute`.
    pub fn value(&self, attribute: Attribute) -> usize {
        match attribute {
            Attribute::Color => self.color,
            Attribute::Location => self.location,
        }
    }
}

const YES: &[&str] = &[
    "yes",
    "yeah",
    "yes, that's it",
    "that's the one",
    "correct",
    "yep",
    "that's right",
    "yes please",
];
const NO: &[&str] = &[
    "no",
    "nope",
    "not that one",
    "no, the other one",
    "wrong one",
    "that's not it",
    "no, not that",
];
const COLOUR_FORMS: &[&str] = &[
    "{}",
    "it's {}",
    "the {} one",
    "it's the {} one",
    "{}, I think",
];
const PLACE_FORMS: &[&str] = &["{}", "it's {}", "the one {}"];

/// Ways to say each location cell, in [`shm_types::LOCATIONS`] order.
const PLACES: [&[&str]; 9] = [
    &["top left", "upper left", "at the top left"],
    &["at the top", "top middle", "at the back"],
    &["top right", "upper right", "at the top right"],
    &["on the left", "left", "middle left"],
    &["in the middle", "in the centre", "center"],
    &["on the right", "right side", "middle right"],
    &["bottom left", "lower left", "in front on the left"],
    &["at the bottom", "near me", "in front"],
    &["bottom right", "lower right", "in front on the right"],
];

/// A user with a fixed target and a seeded random source.
#[derive(Debug, Clone)]
pub struct SimulatedUser {
    truth: TargetTruth,
    reliability: f64,
    description_rate: f64,
    rng: ChaCha8Rng,
    /// The target's centre in the base frame, m, when the user stands in a scene.
    target_centre_in_base_m: Option<[f64; 3]>,
    /// Where the arm last pointed, base frame, m: a person looks at the arm, not at indices.
    pointed_at_in_base_m: Option<[f64; 3]>,
}

/// A pointing motion aimed within this of an object's centre (x-y, m) points at that object.
pub const POINTED_AT_M: f64 = 0.05;

/// A grounded object is the target when its centroid lies within this of the target's centre, m.
const GROUNDED_AT_M: f64 = 0.1;

/// The scene's truth names no target for the user to mean.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("the scene's truth has no target")]
pub struct NoTarget;

impl SimulatedUser {
    /// A user meaning the object with `truth`, truthful with probability `reliability`, never
    /// describing afresh.
    pub fn new(truth: TargetTruth, reliability: f64, seed: u64) -> Self {
        Self {
            truth,
            reliability,
            description_rate: 0.0,
            rng: ChaCha8Rng::seed_from_u64(seed),
            target_centre_in_base_m: None,
            pointed_at_in_base_m: None,
        }
    }

    /// A user in the scene of `truth` meaning its target, as seen through `camera` (whose
    /// image is `width_px` x `height_px`): its colour, the image cell it lies in, and the fresh
    /// descriptions the scene allows.
    pub fn in_scene(
        truth: &SceneTruth,
        camera: &PinholeCamera,
        (width_px, height_px): (u32, u32),
        reliability: f64,
        seed: u64,
    ) -> Result<Self, NoTarget> {
        let target = truth.target_object().ok_or(NoTarget)?;
        let centre = centre_of(target);
        let location = image_cell_of(target, camera, (width_px, height_px));
        let truth = TargetTruth {
            color: usize::from(target.colors[0]),
            location,
            descriptions: fresh_descriptions(truth),
        };
        Ok(Self {
            target_centre_in_base_m: Some(centre),
            ..Self::new(truth, reliability, seed)
        })
    }

    /// Sees a motion the robot was asked for: a pointing is what "this one" refers to.
    pub fn see_motion(&mut self, motion: &MotionRequest) {
        if motion.kind == MotionKind::PointAt as u8 {
            self.pointed_at_in_base_m = Some(motion.target_in_base.translation_m);
        }
    }

    /// Answers `question` about the scene, given the robot's latest `grounding`: a pointing
    /// question is about where the arm points; any other is about the grounded object at the
    /// target (none when the robot does not see it there).
    pub fn respond(
        &mut self,
        question: &DialogueQuestion,
        grounding: Option<&GroundingResult>,
    ) -> DialogueAnswer {
        let Some(centre) = self.target_centre_in_base_m else {
            return self.answer(question, None);
        };
        let target_index = match (question.kind(), self.pointed_at_in_base_m) {
            (Ok(QuestionKind::AskPoint), Some(p)) => {
                let at_target = (p[0] - centre[0]).hypot(p[1] - centre[1]) < POINTED_AT_M;
                at_target.then_some(question.pointed_object as usize)
            }
            _ => grounding.and_then(|g| nearest_object(g, centre)),
        };
        self.answer(question, target_index)
    }

    /// The same user, answering with a fresh description with probability `rate` (when it
    /// has one).
    pub fn describing(mut self, rate: f64) -> Self {
        self.description_rate = rate;
        self
    }

    /// Answers `question` in words. `target_index` is the index, among the objects the
    /// question refers to, of the user's target (`None` when the robot does not see it).
    pub fn answer(
        &mut self,
        question: &DialogueQuestion,
        target_index: Option<usize>,
    ) -> DialogueAnswer {
        let mut answer = DialogueAnswer {
            query_id: question.query_id,
            question_id: question.question_id,
            trail: question.trail,
            ..Default::default()
        };
        let describes =
            !self.truth.descriptions.is_empty() && self.rng.random::<f64>() < self.description_rate;
        let text = match question.kind() {
            Ok(QuestionKind::Inform) => "ok".to_owned(),
            _ if describes => {
                let k = self.rng.random_range(0..self.truth.descriptions.len());
                self.truth.descriptions[k].clone()
            }
            Ok(QuestionKind::AskAttribute) => {
                match Attribute::decode("question.attribute", question.attribute) {
                    Ok(attribute) => {
                        let value = self.attribute_value(attribute);
                        self.say_value(attribute, value)
                    }
                    Err(_) => "I don't understand".to_owned(),
                }
            }
            Ok(QuestionKind::AskPoint) => {
                let is_target = target_index == Some(question.pointed_object as usize);
                self.say_yes_no(is_target)
            }
            Ok(QuestionKind::AskDescribe) => {
                let fits = question
                    .offered()
                    .iter()
                    .zip(Attribute::ALL)
                    .all(|(&v, &a)| usize::from(v) == self.truth.value(a));
                self.say_yes_no(fits)
            }
            Err(_) => "I don't understand".to_owned(),
        };
        answer.text = Text::new(&text);
        answer
    }

    fn pick<'a>(&mut self, options: &[&'a str]) -> &'a str {
        options[self.rng.random_range(0..options.len())]
    }

    fn say_value(&mut self, attribute: Attribute, value: usize) -> String {
        let (forms, word) = match attribute {
            Attribute::Color => {
                let word = match COLORS[value] {
                    // People write both.
                    "gray" if self.rng.random::<bool>() => "grey",
                    w => w,
                };
                (COLOUR_FORMS, word)
            }
            Attribute::Location => (PLACE_FORMS, self.pick(PLACES[value])),
        };
        self.pick(forms).replacen("{}", word, 1)
    }

    fn say_yes_no(&mut self, truth: bool) -> String {
        let says_yes = self.noisy_confirm(truth);
        self.pick(if says_yes { YES } else { NO }).to_owned()
    }

    fn truthful(&mut self) -> bool {
        self.rng.random::<f64>() < self.reliability
    }

    /// The target's true value of `attribute`, or with probability 1 - reliability a uniformly
    /// random other one.
    pub fn attribute_value(&mut self, attribute: Attribute) -> usize {
        self.noisy_value(self.truth.value(attribute), attribute.values().len())
    }

    /// `truth` among `m` values, or with probability 1 - reliability a uniformly random other
    /// value. The core of every attribute answer, for any attribute.
    pub fn noisy_value(&mut self, truth: usize, m: usize) -> usize {
        if m < 2 || self.truthful() {
            return truth;
        }
        let other = self.rng.random_range(0..m - 1);
        if other >= truth { other + 1 } else { other }
    }

    /// `truth`, or with probability 1 - reliability its negation: every yes/no answer.
    pub fn noisy_confirm(&mut self, truth: bool) -> bool {
        truth == self.truthful()
    }
}

/// Fresh descriptions of the target of `truth` a person could give: its colour and category
/// when no other object shares both, and its category next to its nearest neighbour of another
/// category.
pub fn fresh_descriptions(truth: &SceneTruth) -> Vec<String> {
    let objects = &truth.objects[..(truth.n_objects as usize).min(truth.objects.len())];
    let Some(t) = objects.get(truth.target as usize) else {
        return Vec::new();
    };
    let category = t.category.as_str();
    let colour = COLORS.get(usize::from(t.colors[0])).copied().unwrap_or("");
    let mut out = Vec::new();
    let twins = objects
        .iter()
        .filter(|o| o.category.as_str() == category && o.colors[0] == t.colors[0])
        .count();
    if twins == 1 && !colour.is_empty() {
        out.push(format!("the {colour} {category}"));
    }
    let distance = |o: &shm_types::TrueObject| {
        let (a, b) = (o.position_in_base_m, t.position_in_base_m);
        (a[0] - b[0]).hypot(a[1] - b[1])
    };
    if let Some(anchor) = objects
        .iter()
        .filter(|o| o.category.as_str() != category)
        .min_by(|a, b| distance(a).total_cmp(&distance(b)))
    {
        out.push(format!(
            "the {category} next to the {}",
            anchor.category.as_str()
        ));
    }
    out
}

/// The cell of the image ([`shm_types::LOCATIONS`]) in which `camera` (its image `width_px` x
/// `height_px`) sees the centre of `o`; the centre cell when it does not see it.
pub fn image_cell_of(
    o: &TrueObject,
    camera: &PinholeCamera,
    (width_px, height_px): (u32, u32),
) -> usize {
    camera
        .project(centre_of(o))
        .map(|[u, v]| vocabulary::location_cell(u / f64::from(width_px), v / f64::from(height_px)))
        .unwrap_or(4)
}

/// The centre of an object's box, base frame, m.
pub fn centre_of(o: &TrueObject) -> [f64; 3] {
    let p = o.position_in_base_m;
    [p[0], p[1], p[2] + o.size_m[2] / 2.0]
}

/// Index of the grounded object whose centroid is nearest `p_in_base`, within
/// [`GROUNDED_AT_M`].
fn nearest_object(g: &GroundingResult, p_in_base: [f64; 3]) -> Option<usize> {
    let distance = |c: [f64; 3]| {
        ((c[0] - p_in_base[0]).powi(2)
            + (c[1] - p_in_base[1]).powi(2)
            + (c[2] - p_in_base[2]).powi(2))
        .sqrt()
    };
    g.objects()
        .iter()
        .enumerate()
        .map(|(i, o)| (i, distance(o.centroid_in_base_m)))
        .filter(|(_, d)| *d < GROUNDED_AT_M)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}

#[cfg(test)]
mod tests {
    use super::*;
    use shm_types::Validate;

    fn truth() -> TargetTruth {
        TargetTruth::new(4, 2)
    }

    fn ask(attribute: Attribute) -> DialogueQuestion {
        DialogueQuestion {
            kind: QuestionKind::AskAttribute as u8,
            attribute: attribute as u8,
            ..Default::default()
        }
    }

    #[test]
    fn a_reliable_user_tells_the_truth_in_words() {
        let mut user = SimulatedUser::new(truth(), 1.0, 7);
        for _ in 0..20 {
            let a = user.answer(&ask(Attribute::Color), None);
            assert!(a.text.as_str().contains("green"), "{}", a.text.as_str());
            assert!(a.validate().is_ok());
            let place = user.answer(&ask(Attribute::Location), None);
            let said = place.text.as_str();
            assert!(PLACES[2].iter().any(|p| said.contains(p)), "{said}");
        }
        let point = DialogueQuestion {
            kind: QuestionKind::AskPoint as u8,
            pointed_object: 3,
            ..Default::default()
        };
        for _ in 0..20 {
            let yes = user.answer(&point, Some(3));
            assert!(YES.contains(&yes.text.as_str()), "{}", yes.text.as_str());
            let no = user.answer(&point, Some(1));
            assert!(NO.contains(&no.text.as_str()), "{}", no.text.as_str());
        }
        let mut describe = DialogueQuestion {
            kind: QuestionKind::AskDescribe as u8,
            pointed_object: 0,
            n_offered: 2,
            ..Default::default()
        };
        describe.offered_values[..2].copy_from_slice(&[4, 2]);
        assert!(YES.contains(&user.answer(&describe, None).text.as_str()));
        describe.offered_values[1] = 5;
        assert!(NO.contains(&user.answer(&describe, None).text.as_str()));
    }

    #[test]
    fn a_describing_user_sometimes_answers_with_a_description() {
        let mut target = truth();
        target.descriptions = vec!["the apple next to the bowl".into()];
        let mut user = SimulatedUser::new(target, 1.0, 3).describing(0.2);
        let n = 2000;
        let described = (0..n)
            .filter(|_| {
                user.answer(&ask(Attribute::Color), None).text.as_str()
                    == "the apple next to the bowl"
            })
            .count();
        let rate = described as f64 / n as f64;
        assert!((rate - 0.2).abs() < 0.03, "{rate}");
    }

    #[test]
    fn noise_rate_matches_reliability_and_never_repeats_the_truth_when_lying() {
        let mut user = SimulatedUser::new(truth(), 0.8, 11);
        let n = 20_000;
        let mut wrong = 0;
        for _ in 0..n {
            let v = user.attribute_value(Attribute::Location);
            assert!(v < 9);
            wrong += usize::from(v != 2);
        }
        let rate = wrong as f64 / n as f64;
        assert!((rate - 0.2).abs() < 0.015, "{rate}");
    }

    #[test]
    fn same_seed_same_answers() {
        let run = |seed| {
            let mut user = SimulatedUser::new(truth(), 0.5, seed);
            (0..50)
                .map(|_| user.answer(&ask(Attribute::Color), None).text)
                .collect::<Vec<_>>()
        };
        assert_eq!(run(3), run(3));
        assert_ne!(run(3), run(4));
    }

    #[test]
    fn a_user_in_the_scene_says_yes_only_where_the_arm_points_at_its_target() {
        let scene = crate::Scene::from_file_or_seed(None, None).unwrap();
        let truth = scene.truth();
        let config = igrasp_config::Config::defaults().unwrap();
        let camera = PinholeCamera::of(&crate::frame_header(&config.camera));
        let size = (config.camera.width_px, config.camera.height_px);
        let mut user = SimulatedUser::in_scene(&truth, &camera, size, 1.0, 3).unwrap();
        let centre = centre_of(truth.target_object().unwrap());
        let point = DialogueQuestion {
            kind: QuestionKind::AskPoint as u8,
            pointed_object: 2,
            ..Default::default()
        };
        let mut pointing = MotionRequest {
            kind: MotionKind::PointAt as u8,
            ..Default::default()
        };
        pointing.target_in_base.translation_m = centre;
        user.see_motion(&pointing);
        let yes = user.respond(&point, None);
        assert!(YES.contains(&yes.text.as_str()), "{}", yes.text.as_str());
        pointing.target_in_base.translation_m = [centre[0] + 0.2, centre[1], centre[2]];
        user.see_motion(&pointing);
        let no = user.respond(&point, None);
        assert!(NO.contains(&no.text.as_str()), "{}", no.text.as_str());
        let empty = SceneTruth::default();
        assert_eq!(
            SimulatedUser::in_scene(&empty, &camera, size, 1.0, 3).err(),
            Some(NoTarget)
        );
    }
}
