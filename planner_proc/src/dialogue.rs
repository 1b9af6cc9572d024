//! The live dialogue: groundings, answers, motion statuses and the clock in; questions, motion
//! requests, re-grounding requests and dialogue events out. A stage with no I/O; `planner_proc`
//! runs it between its subscribers and publishers, tests and the evaluation drive it directly.
//!
//! One query at a time. Its first grounding starts it; the method's policy decides each turn.
//! Answers are words ([`crate::answer_parser`]); a new description of the target is grounded
//! again and fused into the belief; an answer that says nothing, or none within
//! `planner.answer_timeout_s`, is asked once more. A failed grasp is said and lowers that
//! object's belief, and the dialogue goes on. Without groundings for
//! `planner.perception_timeout_s` the robot says it cannot see and goes home.
//!
//! Only attributes with a wire code ([`shm_types::Attribute`]: colour, location) can be asked
//! live; further configured attributes need a grounding source and are skipped here.

use crate::answer_parser::{Expected, ParsedAnswer, parse_answer};
use crate::belief::Belief;
use crate::dialogue_speech as speech;
use crate::model::{Action, Answer, AttributeTable, MAX_ATTRIBUTES, ObservationModel};
use crate::policy::{History, Method, Policy};
use crate::prepared::{AttributeSetError, colour_location_indices};
use igrasp_config::PlannerConfig;
use shm_types::vocabulary::location_distribution;
use shm_types::{
    AnswerKind, Attribute, DialogueAnswer, DialogueEvent, DialogueEventKind, DialogueQuestion,
    FailureReason, GraspStatus, GroundingResult, LatencyTrail, MotionRequest, MotionState,
    MotionStatus, NO_OBJECT, Query, QuestionKind, Stage, Text, WireCode,
};

/// Weight every candidate keeps when a re-grounding is fused, so one description cannot rule
/// out an object the earlier answers favour.
const REGROUND_FLOOR: f64 = 0.05;

/// A failed grasp multiplies that object's belief by this.
const FAILED_GRASP_WEIGHT: f64 = 0.25;

/// Re-grounded objects match the dialogue's within this distance of their centroids, m.
const REGROUND_MATCH_M: f64 = 0.05;

/// How long the arm may take to point before the robot gives up, s.
const POINTING_TIMEOUT_S: f64 = 30.0;

/// How long a re-grounding may take before the dialogue goes on without it, s.
const REGROUND_TIMEOUT_S: f64 = 5.0;

/// How long a grasp (open, approach, close, lift, carry home) may take before the robot gives
/// up on it, s.
const GRASP_TIMEOUT_S: f64 = 120.0;

/// Most events one step emits.
pub const MAX_STEP_EVENTS: usize = 4;

/// What the dialogue wants published, in order: `said`, `question`, `reground`, `motion`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DialogueStep {
    /// Something the robot says before anything else (why a grasp failed, that it gives up).
    pub said: Option<DialogueQuestion>,
    /// A question for the user.
    pub question: Option<DialogueQuestion>,
    /// Ground the target again with the user's new description.
    pub reground: Option<Query>,
    /// A motion for the arm (pointing with a question, a grasp, home).
    pub motion: Option<MotionRequest>,
    /// What happened, for logs, evaluation and pictures.
    pub events: heapless::Vec<DialogueEvent, MAX_STEP_EVENTS>,
    /// Set when the dialogue decided to grasp: (object index, questions asked).
    pub grasping: Option<(usize, u32)>,
    /// Set when the dialogue ended on an object the gripper cannot take: (object index, why).
    /// The robot points at it and says so instead of grasping.
    pub declined: Option<(usize, GraspStatus)>,
}

impl DialogueStep {
    /// Whether the step publishes nothing.
    pub fn is_empty(&self) -> bool {
        *self == Self::default()
    }
}

/// What the dialogue waits for.
#[derive(Debug, Clone, Copy)]
enum Waiting {
    /// Nothing yet: the next turn is being planned.
    Deciding,
    /// The arm points (request `request_id`, sent at `since_ns`) before `question` is asked.
    Pointing {
        request_id: u64,
        question: DialogueQuestion,
        action: Action,
        since_ns: u64,
    },
    /// An answer to `question`, asked at `asked_ns`; `reasked` once it was asked again.
    Answer {
        question: DialogueQuestion,
        action: Action,
        asked_ns: u64,
        reasked: bool,
    },
    /// The grounding of the description the answer to `action` gave (asked at `since_ns`).
    Regrounding {
        revision: u32,
        action: Action,
        since_ns: u64,
    },
    /// The grasp of `object` (request `request_id`, sent at `since_ns`).
    Grasp {
        request_id: u64,
        object: usize,
        since_ns: u64,
    },
    /// The dialogue has ended while the arm points (request `request_id`, waited for since
    /// `since_ns`); once it points, it goes home.
    Farewell { request_id: u64, since_ns: u64 },
}

struct Session {
    query_id: u64,
    grounding: Box<GroundingResult>,
    model: ObservationModel,
    codes: [Attribute; MAX_ATTRIBUTES],
    belief: Belief,
    history: History,
    waiting: Waiting,
    trail: LatencyTrail,
    last_grounding_ns: u64,
    revision: u32,
    grasp_attempts: u32,
    /// The last motion sent (a pointing or a grasp), and whether it waits to be sent again.
    motion: Option<MotionRequest>,
    resend: bool,
    /// How often the last motion has been sent again.
    resends: u32,
}

/// A motion refused for a stale scene is sent again at most this often, then failed.
pub const MAX_STALE_RESENDS: u32 = 2;

/// The dialogue of one query at a time.
pub struct Dialogue {
    method: Method,
    policy: Box<dyn Policy>,
    config: PlannerConfig,
    session: Option<Session>,
    finished_query: u64,
    /// A query that was a word to the robot ("resume"), not a description: never grounded.
    command_query: u64,
    next_request_id: u64,
}

impl Dialogue {
    /// A dialogue planned by Attr-POMDP with `config`.
    pub fn new(config: &PlannerConfig) -> Result<Self, AttributeSetError> {
        Self::with_method(config, Method::Attr, 1)
    }

    /// A dialogue planned by `method` (`seed` drives RandAsk); refused, like the offline
    /// benchmark refuses it, if "color" or "location" do not keep the wire vocabularies.
    pub fn with_method(
        config: &PlannerConfig,
        method: Method,
        seed: u64,
    ) -> Result<Self, AttributeSetError> {
        colour_location_indices(config)?;
        Ok(Self {
            method,
            policy: method.policy(config, seed),
            config: config.clone(),
            session: None,
            finished_query: 0,
            command_query: 0,
            next_request_id: 1,
        })
    }

    /// The method planning the questions.
    pub fn method(&self) -> Method {
        self.method
    }

    /// The current belief, if a dialogue is running.
    pub fn belief(&self) -> Option<&Belief> {
        self.session.as_ref().map(|s| &s.belief)
    }

    /// Whether a dialogue is running.
    pub fn is_running(&self) -> bool {
        self.session.is_some()
    }

    /// Starts the dialogue of a new query from its first grounding; fuses the grounding of a
    /// re-grounding the dialogue asked for; otherwise notes that perception is alive (the scene
    /// is held fixed while asking).
    pub fn on_grounding(&mut self, g: &GroundingResult, now_ns: u64) -> DialogueStep {
        if let Some(s) = self.session.as_mut()
            && s.query_id == g.query_id
        {
            s.last_grounding_ns = now_ns;
            return match s.waiting {
                Waiting::Regrounding {
                    revision, action, ..
                } if g.query_revision == revision => {
                    fuse_regrounding(s, g);
                    // The next decision is made from this grounding.
                    s.trail = g.trail;
                    count_question(s, action);
                    let mut step = DialogueStep::default();
                    push_event(
                        &mut step,
                        s,
                        DialogueEventKind::Regrounded,
                        None,
                        Text::default(),
                        now_ns,
                    );
                    self.next_action(step, now_ns)
                }
                _ => self.resend(),
            };
        }
        let ended = [self.finished_query, self.command_query].contains(&g.query_id);
        if g.query_id == 0 || g.n_objects == 0 || ended {
            return DialogueStep::default();
        }
        let (model, codes) = self.model_of(g);
        self.policy.reset();
        let s = Session {
            query_id: g.query_id,
            grounding: Box::new(*g),
            model,
            codes,
            belief: Belief::from_scores(&scores_of(g)),
            history: History::default(),
            waiting: Waiting::Deciding,
            trail: g.trail,
            last_grounding_ns: now_ns,
            revision: g.query_revision,
            grasp_attempts: 0,
            motion: None,
            resend: false,
            resends: 0,
        };
        let mut step = DialogueStep::default();
        push_event(
            &mut step,
            &s,
            DialogueEventKind::Started,
            None,
            Text::default(),
            now_ns,
        );
        self.session = Some(s);
        self.next_action(step, now_ns)
    }

    /// A request typed or said while no dialogue runs: "resume" (and its like, see
    /// [`speech::asks_to_resume`]) leaves an operator's stop, and is no description to ground
    /// (its grounding is ignored). Anything else waits for its grounding.
    pub fn on_query(&mut self, query: &Query) -> DialogueStep {
        let mut step = DialogueStep::default();
        if self.session.is_some() || !speech::asks_to_resume(query.text.as_str()) {
            return step;
        }
        self.command_query = query.query_id;
        step.said = Some(speech::question(
            query.query_id,
            0,
            query.trail,
            QuestionKind::Inform,
            Text::new(speech::RESUMING),
        ));
        step.motion = Some(speech::resume(self.next_request_id, query.trail));
        self.next_request_id += 1;
        step
    }

    /// Reads the user's answer to the pending question and plans the next turn.
    pub fn on_answer(&mut self, a: &DialogueAnswer, now_ns: u64) -> DialogueStep {
        let Some(s) = self.session.as_mut() else {
            return DialogueStep::default();
        };
        let Waiting::Answer {
            question,
            action,
            reasked,
            ..
        } = s.waiting
        else {
            return DialogueStep::default();
        };
        if a.query_id != s.query_id || a.question_id != question.question_id {
            return DialogueStep::default();
        }
        let mut step = DialogueStep::default();
        let expected = match action {
            Action::AskAttribute(k) if s.codes[k] == Attribute::Color => Expected::Colour,
            Action::AskAttribute(_) => Expected::Location,
            _ => Expected::YesNo,
        };
        let parsed = match a.kind() {
            Ok(AnswerKind::Yes) => ParsedAnswer::Yes,
            Ok(AnswerKind::No) => ParsedAnswer::No,
            Ok(AnswerKind::AttributeValue) => coded_value(a),
            _ => parse_answer(a.text.as_str(), expected),
        };
        match parsed {
            ParsedAnswer::Yes | ParsedAnswer::No => {
                let answer = if parsed == ParsedAnswer::Yes {
                    Answer::Yes
                } else {
                    Answer::No
                };
                self.policy.observe(&s.model, &mut s.belief, action, answer);
            }
            ParsedAnswer::NoWithValues { colour, location } => {
                self.policy
                    .observe(&s.model, &mut s.belief, action, Answer::No);
                hear_values(self.policy.as_mut(), s, action, colour, location);
            }
            ParsedAnswer::Values { colour, location } => {
                hear_values(self.policy.as_mut(), s, action, colour, location)
            }
            ParsedAnswer::Description => {
                s.revision += 1;
                // A fresh trail: the re-grounding is timed from this request, not the frame.
                let mut query = Query {
                    query_id: s.query_id,
                    revision: s.revision,
                    text: a.text,
                    ..Default::default()
                };
                query.trail.stamp(Stage::Captured);
                step.reground = Some(query);
                s.waiting = Waiting::Regrounding {
                    revision: s.revision,
                    action,
                    since_ns: now_ns,
                };
                push_event(
                    &mut step,
                    s,
                    DialogueEventKind::Regrounding,
                    None,
                    a.text,
                    now_ns,
                );
                return step;
            }
            ParsedAnswer::Unintelligible if !reasked => {
                push_event(&mut step, s, DialogueEventKind::Heard, None, a.text, now_ns);
                ask_again(&mut step, s, "Sorry, I didn't understand. ", now_ns);
                return step;
            }
            // Asked twice and still nothing: the turn is spent, the next one is planned.
            ParsedAnswer::Unintelligible => {}
        }
        // The next decision is made from this answer (the user stamps when it answered).
        s.trail = a.trail;
        if s.trail.at(Stage::Asked).is_none() {
            s.trail.stamp(Stage::Asked);
        }
        count_question(s, action);
        // The belief after the answer, for the pictures of a run.
        push_event(&mut step, s, DialogueEventKind::Heard, None, a.text, now_ns);
        self.next_action(step, now_ns)
    }

    /// Asks the pointing question once the arm points (or failed to: the words still tell),
    /// and follows the grasp: done ends the dialogue, a failure is said and the dialogue goes on.
    pub fn on_motion_status(&mut self, status: &MotionStatus, now_ns: u64) -> DialogueStep {
        let Some(s) = self.session.as_mut() else {
            return DialogueStep::default();
        };
        let state = status.state();
        if !matches!(state, Ok(MotionState::Done | MotionState::Failed)) {
            return DialogueStep::default();
        }
        let mut step = DialogueStep::default();
        let reason = status.reason().unwrap_or(FailureReason::None);
        let ours = match s.waiting {
            Waiting::Pointing { request_id, .. }
            | Waiting::Grasp { request_id, .. }
            | Waiting::Farewell { request_id, .. } => request_id == status.request_id,
            _ => false,
        };
        if ours && reason == FailureReason::StaleScene && s.resends < MAX_STALE_RESENDS {
            // The controller waits for a fresh view of the table: so does the dialogue, and
            // sends the motion again with the next grounding (a few times: then it is said).
            s.resend = true;
            return step;
        }
        match s.waiting {
            Waiting::Pointing {
                request_id,
                question,
                action,
                ..
            } if request_id == status.request_id => {
                if state == Ok(MotionState::Failed) {
                    if let Some(words) = speech::interrupted_words(reason) {
                        // Someone stopped the arm or took it over: it stays where it is.
                        return self.give_up(step, words, now_ns, false);
                    }
                    let words =
                        speech::motion_failure_words("point at it", reason, status.detail.as_str());
                    if reason == FailureReason::ControllerFault {
                        return self.give_up(step, words, now_ns, false);
                    }
                    // Without the arm pointing, "this one" means nothing: say why and describe
                    // it instead.
                    if let Action::AskPoint(i) = action {
                        step.said = Some(inform(s, words));
                        let q = describe_question(s, i, question.question_id, question.trail);
                        ask(&mut step, s, q, Action::Describe(i), now_ns);
                        return step;
                    }
                }
                ask(&mut step, s, question, action, now_ns);
                step
            }
            Waiting::Farewell { request_id, .. } if request_id == status.request_id => {
                // Home only after a pointing that ended by itself: never after a fault, a
                // stop or someone else's request.
                if let Some(words) = speech::interrupted_words(reason) {
                    return self.give_up(step, words, now_ns, false);
                }
                if reason != FailureReason::ControllerFault {
                    step.motion = Some(speech::go_home(self.next_request_id, s.trail));
                    self.next_request_id += 1;
                }
                self.end();
                step
            }
            Waiting::Grasp {
                request_id, object, ..
            } if request_id == status.request_id => {
                if state == Ok(MotionState::Done) {
                    push_event(
                        &mut step,
                        s,
                        DialogueEventKind::Grasped,
                        Some(object),
                        Text::default(),
                        now_ns,
                    );
                    self.end();
                    return step;
                }
                s.grasp_attempts += 1;
                let words = speech::grasp_failure_words(reason, status.detail.as_str());
                push_event(
                    &mut step,
                    s,
                    DialogueEventKind::GraspFailed,
                    Some(object),
                    words,
                    now_ns,
                );
                match reason {
                    // A faulted arm waits for a person to recover it: no second try.
                    FailureReason::ControllerFault => {
                        let mut said = words;
                        said.push_str(". I stop here until my arm is recovered.");
                        return self.give_up(step, said, now_ns, false);
                    }
                    // Stopped by someone, or taken over: the arm stays where it is.
                    FailureReason::Preempted | FailureReason::Stopped => {
                        let said = speech::interrupted_words(reason).unwrap_or(words);
                        return self.give_up(step, said, now_ns, false);
                    }
                    // Refused as it stands: the arm stays where it is.
                    FailureReason::Rejected | FailureReason::StaleScene | FailureReason::None => {
                        let mut said = words;
                        said.push_str(". I stop here.");
                        return self.give_up(step, said, now_ns, false);
                    }
                    FailureReason::GraspMissed
                    | FailureReason::Unreachable
                    | FailureReason::Workspace
                    | FailureReason::Collision
                    | FailureReason::LimitViolation => {}
                }
                if s.grasp_attempts >= self.config.max_grasp_attempts {
                    let mut said = words;
                    said.push_str(". I have tried enough and stop here.");
                    return self.give_up(step, said, now_ns, true);
                }
                let mut said = inform(s, words);
                said.pointed_object = object as u32;
                step.said = Some(said);
                // A missed grasp may take on a second try; a plan refused for this object (out of
                // reach, in collision) will be refused again: the next object is tried.
                if reason == FailureReason::GraspMissed {
                    s.belief.reweight(|x| {
                        if x == object {
                            FAILED_GRASP_WEIGHT
                        } else {
                            1.0
                        }
                    });
                } else {
                    s.belief.reject(object);
                }
                self.policy.grasp_failed(object);
                self.next_action(step, now_ns)
            }
            _ => step,
        }
    }

    /// The clock: asks again when no answer came in time, then gives up; gives up when
    /// perception has gone quiet. Call it every loop turn.
    pub fn on_tick(&mut self, now_ns: u64) -> DialogueStep {
        let Some(s) = self.session.as_mut() else {
            return DialogueStep::default();
        };
        let step = DialogueStep::default();
        let perception_ns = secs_to_ns(self.config.perception_timeout_s);
        let seeing = !matches!(s.waiting, Waiting::Grasp { .. } | Waiting::Farewell { .. });
        if seeing && now_ns.saturating_sub(s.last_grounding_ns) > perception_ns {
            let said =
                Text::new("I can't see the table any more: my perception stopped. I'm going home.");
            return self.give_up(step, said, now_ns, true);
        }
        // Every other wait has a deadline too: a lost request or status never leaves the
        // dialogue hanging.
        let waited = |since: u64| now_ns.saturating_sub(since);
        match s.waiting {
            Waiting::Pointing { since_ns, .. }
                if waited(since_ns) > secs_to_ns(POINTING_TIMEOUT_S) =>
            {
                // The arm's state is unknown: it is left where it is.
                let said = Text::new("My arm did not get there to point, so I stop here.");
                return self.give_up(step, said, now_ns, false);
            }
            Waiting::Grasp { since_ns, .. } if waited(since_ns) > secs_to_ns(GRASP_TIMEOUT_S) => {
                let said = Text::new("The grasp did not finish in time, so I stop here.");
                return self.give_up(step, said, now_ns, false);
            }
            Waiting::Farewell { since_ns, .. }
                if waited(since_ns) > secs_to_ns(POINTING_TIMEOUT_S) =>
            {
                // The pointing never reported back: leave the arm where it is.
                self.end();
                return step;
            }
            Waiting::Regrounding {
                action, since_ns, ..
            } if waited(since_ns) > secs_to_ns(REGROUND_TIMEOUT_S) => {
                // Go on without the description's grounding: the turn is spent.
                count_question(s, action);
                return self.next_action(step, now_ns);
            }
            _ => {}
        }
        let Waiting::Answer {
            asked_ns, reasked, ..
        } = s.waiting
        else {
            return step;
        };
        if now_ns.saturating_sub(asked_ns) <= secs_to_ns(self.config.answer_timeout_s) {
            return step;
        }
        if reasked {
            let said = Text::new("I didn't hear an answer, so I stop here and go home.");
            return self.give_up(step, said, now_ns, true);
        }
        let mut step = step;
        ask_again(&mut step, s, "Sorry, I didn't hear you. ", now_ns);
        step
    }

    /// Says `said`, goes home when `home` (never after a fault or a stop: the arm stays where
    /// it is then), and ends the dialogue.
    fn give_up(
        &mut self,
        mut step: DialogueStep,
        said: Text,
        now_ns: u64,
        home: bool,
    ) -> DialogueStep {
        let Some(s) = self.session.as_mut() else {
            return step;
        };
        push_event(&mut step, s, DialogueEventKind::GaveUp, None, said, now_ns);
        step.said = Some(inform(s, said));
        // The controller refuses a new motion while one runs: home follows the pointing.
        if let (true, Waiting::Pointing { request_id, .. }) = (home, s.waiting) {
            s.waiting = Waiting::Farewell {
                request_id,
                since_ns: now_ns,
            };
            return step;
        }
        if home {
            step.motion = Some(speech::go_home(self.next_request_id, s.trail));
            self.next_request_id += 1;
        }
        self.end();
        step
    }

    fn end(&mut self) {
        if let Some(s) = self.session.take() {
            self.finished_query = s.query_id;
        }
    }

    /// The observation model of a grounding: colour rows from its colour probabilities,
    /// location rows from where the objects are in the image.
    fn model_of(&self, g: &GroundingResult) -> (ObservationModel, [Attribute; MAX_ATTRIBUTES]) {
        let (w, h) = (f64::from(g.image_size_px[0]), f64::from(g.image_size_px[1]));
        let eps = self.config.attribute_noise;
        let mut tables = [AttributeTable::new(1); MAX_ATTRIBUTES];
        let mut codes = [Attribute::Color; MAX_ATTRIBUTES];
        let mut n = 0;
        for a in &self.config.attributes {
            let code = match a.name.as_str() {
                "color" => Attribute::Color,
                "location" => Attribute::Location,
                _ => continue,
            };
            if n == MAX_ATTRIBUTES {
                break;
            }
            let mut t = AttributeTable::new(code.values().len());
            for (x, o) in g.objects().iter().enumerate() {
                match code {
                    Attribute::Color => t.set_row(x, &o.color_prob, eps),
                    Attribute::Location => t.set_row(
                        x,
                        &location_distribution(
                            o.centre_px[0] / w.max(1.0),
                            o.centre_px[1] / h.max(1.0),
                            self.config.location_lambda,
                        ),
                        eps,
                    ),
                }
            }
            codes[n] = code;
            tables[n] = t;
            n += 1;
        }
        let position = |c: Attribute| codes[..n].iter().position(|k| *k == c);
        let model = ObservationModel::new(
            g.objects().len(),
            &tables[..n],
            self.config.point_yes_probability,
            position(Attribute::Color).zip(position(Attribute::Location)),
        );
        (model, codes)
    }

    /// Plans the next turn and adds it to `step`.
    fn next_action(&mut self, mut step: DialogueStep, now_ns: u64) -> DialogueStep {
        let Some(s) = self.session.as_mut() else {
            return step;
        };
        let mut action = self.policy.decide(&s.model, &s.belief, &s.history);
        if action.is_question() && s.history.questions >= self.config.question_cap {
            action = Action::Grasp(s.belief.best().0);
        }
        let mut trail = s.trail;
        trail.stamp(Stage::Decided);
        let question_id = u64::from(s.history.questions);
        let request_id = self.next_request_id;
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
                let mut q = speech::question(
                    s.query_id,
                    question_id,
                    trail,
                    QuestionKind::Inform,
                    Text::new(text),
                );
                q.pointed_object = i as u32;
                push_event(
                    &mut step,
                    s,
                    DialogueEventKind::Declined,
                    Some(i),
                    q.text,
                    now_ns,
                );
                step.question = Some(q);
                step.motion = Some(speech::point_at(request_id, o, trail));
                self.next_request_id += 1;
                step.declined = Some((i, why));
                // Over, but the arm goes home once it has pointed (see `on_motion_status`).
                s.waiting = Waiting::Farewell {
                    request_id,
                    since_ns: now_ns,
                };
            }
            Action::Grasp(i) => {
                step.motion = Some(speech::grasp(request_id, &s.grounding.objects[i], trail));
                self.next_request_id += 1;
                step.grasping = Some((i, s.history.questions));
                s.waiting = Waiting::Grasp {
                    request_id,
                    object: i,
                    since_ns: now_ns,
                };
                push_event(
                    &mut step,
                    s,
                    DialogueEventKind::Grasping,
                    Some(i),
                    Text::default(),
                    now_ns,
                );
            }
            Action::AskAttribute(k) => {
                let code = s.codes[k];
                let (offered, n) = speech::offered_values(&s.model.attributes[k], &s.belief);
                let mut words = [""; speech::MAX_OFFERED];
                for (w, &v) in words.iter_mut().zip(&offered[..n]) {
                    *w = code.values()[usize::from(v)];
                }
                let text = speech::attribute_question(code.name(), &words[..n]);
                let mut q = speech::question(
                    s.query_id,
                    question_id,
                    trail,
                    QuestionKind::AskAttribute,
                    text,
                );
                q.attribute = code.code();
                q.n_offered = n as u8;
                q.offered_values[..n].copy_from_slice(&offered[..n]);
                ask(&mut step, s, q, action, now_ns);
            }
            Action::Describe(i) => {
                let q = describe_question(s, i, question_id, trail);
                ask(&mut step, s, q, action, now_ns);
            }
            Action::AskPoint(i) => {
                let o = &s.grounding.objects[i];
                let mut q = speech::question(
                    s.query_id,
                    question_id,
                    trail,
                    QuestionKind::AskPoint,
                    Text::new("do you mean this one?"),
                );
                q.pointed_object = i as u32;
                // Asked once the arm points; see `on_motion_status`.
                s.waiting = Waiting::Pointing {
                    request_id,
                    question: q,
                    action,
                    since_ns: now_ns,
                };
                step.motion = Some(speech::point_at(request_id, o, trail));
                self.next_request_id += 1;
            }
        }
        if let Some(s) = self.session.as_mut() {
            s.motion = step.motion;
            s.resends = 0;
        }
        step
    }

    /// The motion the controller refused for a scene too old, sent again now that a fresh
    /// grounding has come, under a request id of its own (its time-out still counts from the
    /// first sending).
    fn resend(&mut self) -> DialogueStep {
        let mut step = DialogueStep::default();
        let Some(s) = self.session.as_mut() else {
            return step;
        };
        let Some(mut motion) = s.motion.filter(|_| s.resend) else {
            return step;
        };
        s.resend = false;
        s.resends += 1;
        let request_id = self.next_request_id;
        self.next_request_id += 1;
        match &mut s.waiting {
            Waiting::Pointing { request_id: r, .. }
            | Waiting::Grasp { request_id: r, .. }
            | Waiting::Farewell { request_id: r, .. } => *r = request_id,
            _ => return step,
        }
        motion.request_id = request_id;
        s.motion = Some(motion);
        step.motion = Some(motion);
        step
    }
}

/// What the robot says in the dialogue of `s`, asking nothing.
fn inform(s: &Session, words: Text) -> DialogueQuestion {
    speech::question(
        s.query_id,
        u64::from(s.history.questions),
        s.trail,
        QuestionKind::Inform,
        words,
    )
}

/// Asks `q` (for `action`) now and waits for its answer.
fn ask(step: &mut DialogueStep, s: &mut Session, q: DialogueQuestion, action: Action, now_ns: u64) {
    s.waiting = Waiting::Answer {
        question: q,
        action,
        asked_ns: now_ns,
        reasked: false,
    };
    push_event(
        step,
        s,
        DialogueEventKind::Asked,
        question_object(&q),
        q.text,
        now_ns,
    );
    step.question = Some(q);
}

/// Asks the pending question once more, `why` before it, and notes that it was asked again.
fn ask_again(step: &mut DialogueStep, s: &mut Session, why: &str, now_ns: u64) {
    let Waiting::Answer {
        question, action, ..
    } = s.waiting
    else {
        return;
    };
    let mut again = question;
    again.text = Text::new(why);
    again.text.push_str(question.text.as_str());
    s.waiting = Waiting::Answer {
        question,
        action,
        asked_ns: now_ns,
        reasked: true,
    };
    push_event(
        step,
        s,
        DialogueEventKind::Asked,
        question_object(&again),
        again.text,
        now_ns,
    );
    step.question = Some(again);
}

/// Attribute values heard in the answer to `action`: the asked attribute goes through the
/// policy; a value volunteered for another attribute (or alongside a no) is evidence all the
/// same.
fn hear_values(
    policy: &mut dyn Policy,
    s: &mut Session,
    action: Action,
    colour: Option<u8>,
    location: Option<u8>,
) {
    for (code, value) in [(Attribute::Color, colour), (Attribute::Location, location)] {
        let (Some(v), Some(k)) = (value, s.codes.iter().position(|c| *c == code)) else {
            continue;
        };
        let asked = Action::AskAttribute(k);
        if asked == action {
            policy.observe(&s.model, &mut s.belief, asked, Answer::Value(v.into()));
        } else if k < s.model.n_attributes {
            s.belief.update(&s.model, asked, Answer::Value(v.into()));
        }
    }
}

/// "Is it the red one at the top left?" about object `i`: its likeliest colour and cell.
fn describe_question(
    s: &Session,
    i: usize,
    question_id: u64,
    trail: LatencyTrail,
) -> DialogueQuestion {
    let top = |c: Attribute| {
        s.codes[..s.model.n_attributes]
            .iter()
            .position(|k| *k == c)
            .map_or(0, |k| s.model.attributes[k].top_value(i))
    };
    let (colour, cell) = (top(Attribute::Color), top(Attribute::Location));
    let text = speech::describe_question(colour, cell);
    let mut q = speech::question(
        s.query_id,
        question_id,
        trail,
        QuestionKind::AskDescribe,
        text,
    );
    q.pointed_object = i as u32;
    q.n_offered = 2;
    q.offered_values[..2].copy_from_slice(&[colour as u8, cell as u8]);
    q
}

/// A coded attribute answer as parsed values.
fn coded_value(a: &DialogueAnswer) -> ParsedAnswer {
    match Attribute::decode("answer.attribute", a.attribute) {
        Ok(Attribute::Color) => ParsedAnswer::Values {
            colour: Some(a.value),
            location: None,
        },
        Ok(Attribute::Location) => ParsedAnswer::Values {
            colour: None,
            location: Some(a.value),
        },
        Err(_) => ParsedAnswer::Unintelligible,
    }
}

/// The question was asked and answered (usefully or not).
fn count_question(s: &mut Session, action: Action) {
    s.history.questions += 1;
    if let Action::AskAttribute(k) = action {
        s.history.used_attributes |= 1 << k;
    }
}

fn question_object(q: &DialogueQuestion) -> Option<usize> {
    (q.pointed_object != NO_OBJECT).then_some(q.pointed_object as usize)
}

/// Fuses the scores of a re-grounding into the belief: each candidate is weighted by the score
/// of the re-grounded object at its place (objects are matched by centroid, as a newer frame
/// may list them in another order), plus [`REGROUND_FLOOR`].
fn fuse_regrounding(s: &mut Session, g: &GroundingResult) {
    let fresh = Belief::from_scores(&scores_of(g));
    let mine = s.grounding.objects();
    let theirs = g.objects();
    let neutral = 1.0 / theirs.len().max(1) as f64;
    let weight = |x: usize| {
        let c = mine[x].centroid_in_base_m;
        let nearest = theirs
            .iter()
            .enumerate()
            .map(|(y, o)| {
                let d = o.centroid_in_base_m;
                (
                    y,
                    ((c[0] - d[0]).powi(2) + (c[1] - d[1]).powi(2) + (c[2] - d[2]).powi(2)).sqrt(),
                )
            })
            .filter(|(_, d)| *d < REGROUND_MATCH_M)
            .min_by(|a, b| a.1.total_cmp(&b.1));
        REGROUND_FLOOR + nearest.map_or(neutral, |(y, _)| fresh.probabilities()[y])
    };
    s.belief.reweight(weight);
}

fn scores_of(g: &GroundingResult) -> heapless::Vec<f64, { shm_types::MAX_OBJECTS }> {
    g.objects().iter().map(|o| o.target_score).collect()
}

fn push_event(
    step: &mut DialogueStep,
    s: &Session,
    kind: DialogueEventKind,
    object: Option<usize>,
    text: Text,
    now_ns: u64,
) {
    let mut e = DialogueEvent {
        query_id: s.query_id,
        time_ns: now_ns,
        kind: kind as u8,
        questions: s.history.questions,
        object: object.map_or(NO_OBJECT, |o| o as u32),
        n_objects: s.belief.len() as u32,
        text,
        ..Default::default()
    };
    e.belief = *s.belief.as_array();
    for (c, o) in e.centroid_in_base_m.iter_mut().zip(s.grounding.objects()) {
        *c = o.centroid_in_base_m;
    }
    // A step emits at most a handful; a full list drops the rest rather than fail the turn.
    let _ = step.events.push(e);
}

fn secs_to_ns(s: f64) -> u64 {
    (s * 1e9) as u64
}
