//! The live dialogue: grounding results and answers in, questions and motion requests out.
//! A stage with no I/O; `planner_proc` runs it between its subscribers and publishers.
//!
//! Only attributes with a wire code ([`shm_types::Attribute`]: colour, location) can be asked
//! live; further configured attributes need a grounding source and are skipped here.

use crate::attr_pomdp::AttrPomdp;
use crate::belief::Belief;
use crate::model::{Action, Answer, AttributeTable, MAX_ATTRIBUTES, ObservationModel};
use crate::policy::History;
use crate::prepared::{AttributeSetError, colour_location_indices};
use igrasp_config::PlannerConfig;
use shm_types::vocabulary::location_distribution;
use shm_types::{
    AnswerKind, Attribute, DialogueAnswer, DialogueQuestion, GraspStatus, GroundingResult,
    LatencyTrail, MotionKind, MotionRequest, MotionState, MotionStatus, NO_OBJECT, ObjectGrounding,
    Pose, QuestionKind, Stage, Text, WireCode,
};

/// What the dialogue wants published.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DialogueStep {
    /// A question for the user.
    pub question: Option<DialogueQuestion>,
    /// A motion for the arm (pointing with a question, or the final grasp).
    pub motion: Option<MotionRequest>,
    /// Set when the dialogue ended with a grasp: (object index, questions asked).
    pub finished: Option<(usize, u32)>,
    /// Set when the dialogue ended on an object the gripper cannot take: (object index, why).
    /// The robot points at it and says so instead of grasping.
    pub declined: Option<(usize, GraspStatus)>,
}

struct Session {
    query_id: u64,
    grounding: Box<GroundingResult>,
    model: ObservationModel,
    codes: [Attribute; MAX_ATTRIBUTES],
    belief: Belief,
    history: History,
    pending: Option<(u64, Action)>,
    /// "Do you mean this one?" waits for the pointing motion with this request id.
    deferred: Option<(u64, DialogueQuestion)>,
    trail: LatencyTrail,
}

/// The dialogue of one query at a time.
pub struct Dialogue {
    planner: AttrPomdp,
    config: PlannerConfig,
    session: Option<Session>,
    finished_query: u64,
    next_request_id: u64,
}

impl Dialogue {
    /// A dialogue planned by Attr-POMDP with `config`; refused, like the offline benchmark
    /// refuses it, if "color" or "location" do not keep the wire vocabularies.
    pub fn new(config: &PlannerConfig) -> Result<Self, AttributeSetError> {
        colour_location_indices(config)?;
        Ok(Self {
            planner: AttrPomdp::new(config),
            config: config.clone(),
            session: None,
            finished_query: 0,
            next_request_id: 1,
        })
    }

    /// The current belief, if a dialogue is running.
    pub fn belief(&self) -> Option<&Belief> {
        self.session.as_ref().map(|s| &s.belief)
    }

    /// Starts the dialogue of a new query from its first grounding; later groundings of the same
    /// query are ignored (the scene is held fixed while asking).
    pub fn on_grounding(&mut self, g: &GroundingResult) -> DialogueStep {
        let running = self
            .session
            .as_ref()
            .is_some_and(|s| s.query_id == g.query_id);
        if g.query_id == 0 || g.n_objects == 0 || running || g.query_id == self.finished_query {
            return DialogueStep::default();
        }
        let (w, h) = (f64::from(g.image_size_px[0]), f64::from(g.image_size_px[1]));
        let eps = self.config.attribute_noise;
        let mut tables = Vec::with_capacity(MAX_ATTRIBUTES);
        let mut codes = [Attribute::Color; MAX_ATTRIBUTES];
        for a in &self.config.attributes {
            let code = match a.name.as_str() {
                "color" => Attribute::Color,
                "location" => Attribute::Location,
                _ => continue,
            };
            let mut t = AttributeTable::new(code.values().len());
            for (x, o) in g.objects().iter().enumerate() {
                match code {
                    Attribute::Color => t.set_row(x, &o.color_prob, eps),
                    Attribute::Location => t.set_row(
                        x,
                        &location_distribution(
                            o.centre_px[0] / w,
                            o.centre_px[1] / h,
                            self.config.location_lambda,
                        ),
                        eps,
                    ),
                }
            }
            if tables.len() < MAX_ATTRIBUTES {
                codes[tables.len()] = code;
                tables.push(t);
            }
        }
        let colour = codes[..tables.len()]
            .iter()
            .position(|c| *c == Attribute::Color);
        let location = codes[..tables.len()]
            .iter()
            .position(|c| *c == Attribute::Location);
        let model = ObservationModel::new(
            g.objects().len(),
            &tables,
            self.config.point_yes_probability,
            colour.zip(location),
        );
        let scores: Vec<f64> = g.objects().iter().map(|o| o.target_score).collect();
        self.session = Some(Session {
            query_id: g.query_id,
            grounding: Box::new(*g),
            model,
            codes,
            belief: Belief::from_scores(&scores),
            history: History::default(),
            pending: None,
            deferred: None,
            trail: g.trail,
        });
        self.next_action()
    }

    /// Folds in the user's answer to the pending question and plans the next action.
    pub fn on_answer(&mut self, a: &DialogueAnswer) -> DialogueStep {
        let Some(s) = self.session.as_mut() else {
            return DialogueStep::default();
        };
        let Some((question_id, action)) = s.pending else {
            return DialogueStep::default();
        };
        if a.query_id != s.query_id || a.question_id != question_id {
            return DialogueStep::default();
        }
        s.pending = None;
        let answer = match a.kind() {
            Ok(AnswerKind::Yes) => Some(Answer::Yes),
            Ok(AnswerKind::No) => Some(Answer::No),
            // An answer about another attribute than the one asked carries no usable value.
            Ok(AnswerKind::AttributeValue) => match action {
                Action::AskAttribute(k) if s.codes[k].code() == a.attribute => {
                    Some(Answer::Value(usize::from(a.value)))
                }
                _ => None,
            },
            _ => None,
        };
        if let Some(answer) = answer {
            s.belief.update(&s.model, action, answer);
        }
        s.history.questions += 1;
        if let Action::AskAttribute(k) = action {
            s.history.used_attributes |= 1 << k;
        }
        self.next_action()
    }

    /// Releases the pointing question once the arm points (or failed to: the question is asked
    /// anyway, the user can still tell from the words).
    pub fn on_motion_status(&mut self, status: &MotionStatus) -> DialogueStep {
        let Some(s) = self.session.as_mut() else {
            return DialogueStep::default();
        };
        let finished = matches!(status.state(), Ok(MotionState::Done | MotionState::Failed));
        match s.deferred {
            Some((request_id, question)) if request_id == status.request_id && finished => {
                s.deferred = None;
                DialogueStep {
                    question: Some(question),
                    ..Default::default()
                }
            }
            _ => DialogueStep::default(),
        }
    }

    fn next_action(&mut self) -> DialogueStep {
        let Some(s) = self.session.as_mut() else {
            return DialogueStep::default();
        };
        let mut action = self
            .planner
            .decide(&s.model, &s.belief, s.history.used_attributes);
        if action.is_question() && s.history.questions >= self.config.question_cap {
            action = Action::Grasp(s.belief.best().0);
        }
        let mut trail = s.trail;
        trail.stamp(Stage::Decided);
        let question_id = u64::from(s.history.questions);
        let mut step = DialogueStep::default();
        match action {
            Action::Grasp(i) if !s.grounding.objects[i].is_graspable() => {
                // Never grasp what perception says the gripper cannot take: point and say why.
                let o = &s.grounding.objects[i];
                let why = o.grasp();
                let text = match why {
                    GraspStatus::TooWide => {
                        "I can't pick this one up: it is wider than my gripper opens"
                    }
                    GraspStatus::TooFlat => {
                        "I can't pick this one up: it is too flat to take from above"
                    }
                    GraspStatus::Blocked | GraspStatus::Graspable => {
                        "I can't pick this one up: there is no room for my fingers around it"
                    }
                };
                let mut q = question(s.query_id, question_id, trail, QuestionKind::Inform, text);
                q.pointed_object = i as u32;
                step.question = Some(q);
                step.motion = Some(point_at(self.next_request_id, o, trail));
                self.next_request_id += 1;
                step.declined = Some((i, why));
                self.finished_query = s.query_id;
                self.session = None;
            }
            Action::Grasp(i) => {
                let o = &s.grounding.objects[i];
                step.motion = Some(MotionRequest {
                    request_id: self.next_request_id,
                    object_id: o.id,
                    target_in_base: o.grasp_in_base,
                    gripper_width_m: o.grasp_width_m,
                    grasp_force_n: 60.0,
                    speed_fraction: 0.3,
                    trail,
                    kind: MotionKind::Grasp as u8,
                    ..Default::default()
                });
                self.next_request_id += 1;
                step.finished = Some((i, s.history.questions));
                self.finished_query = s.query_id;
                self.session = None;
            }
            Action::AskAttribute(k) => {
                let code = s.codes[k];
                let offered = offered_values(&s.model.attributes[k], &s.belief);
                let words: Vec<&str> = offered
                    .iter()
                    .map(|&v| code.values()[usize::from(v)])
                    .collect();
                let text = format!(
                    "what is the {} of your target, {}?",
                    code.name(),
                    words.join(" or ")
                );
                let mut q = question(
                    s.query_id,
                    question_id,
                    trail,
                    QuestionKind::AskAttribute,
                    &text,
                );
                q.attribute = code.code();
                q.n_offered = offered.len() as u8;
                q.offered_values[..offered.len()].copy_from_slice(&offered);
                step.question = Some(q);
                s.pending = Some((question_id, action));
            }
            Action::AskPoint(i) | Action::Describe(i) => {
                let o = &s.grounding.objects[i];
                let mut q = question(
                    s.query_id,
                    question_id,
                    trail,
                    QuestionKind::AskPoint,
                    "do you mean this one?",
                );
                q.pointed_object = i as u32;
                // Asked once the arm points; see `on_motion_status`.
                s.deferred = Some((self.next_request_id, q));
                step.motion = Some(point_at(self.next_request_id, o, trail));
                self.next_request_id += 1;
                s.pending = Some((question_id, Action::AskPoint(i)));
            }
        }
        step
    }
}

/// A request to point at `o`.
fn point_at(request_id: u64, o: &ObjectGrounding, trail: LatencyTrail) -> MotionRequest {
    MotionRequest {
        request_id,
        object_id: o.id,
        target_in_base: Pose {
            translation_m: o.centroid_in_base_m,
            ..Pose::IDENTITY
        },
        speed_fraction: 0.3,
        trail,
        kind: MotionKind::PointAt as u8,
        ..Default::default()
    }
}

fn question(
    query_id: u64,
    question_id: u64,
    trail: LatencyTrail,
    kind: QuestionKind,
    text: &str,
) -> DialogueQuestion {
    DialogueQuestion {
        query_id,
        question_id,
        trail,
        pointed_object: NO_OBJECT,
        kind: kind as u8,
        text: Text::new(text),
        ..Default::default()
    }
}

/// The top values of the likely objects ("red or green"), most likely object first, at most 4.
fn offered_values(table: &AttributeTable, belief: &Belief) -> Vec<u8> {
    let p = belief.probabilities();
    let (_, max) = belief.best();
    let mut order: Vec<usize> = (0..p.len()).filter(|&x| p[x] >= 0.1 * max).collect();
    order.sort_by(|&a, &b| p[b].total_cmp(&p[a]));
    let mut offered: Vec<u8> = Vec::with_capacity(4);
    for x in order {
        let v = table.top_value(x) as u8;
        if !offered.contains(&v) && offered.len() < 4 {
            offered.push(v);
        }
    }
    offered
}
