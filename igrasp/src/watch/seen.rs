//! What a watch has seen of one run, and what follows from it: the verdict, the decided and
//! the grounded object, how far the target rose. A leaf: the watch fills it, the pictures, the
//! recording and the evaluation read it.

use crate::run_config::MIN_LIFT_M;
use shm_types::{
    COLORS, CameraFrameHeader, DialogueEvent, DialogueEventKind, GroundingResult, MotionRequest,
    ObjectPoses, SceneTruth, TrueObject,
};

/// A grounded object is the world object nearest its centroid (x-y) within this, m.
const MATCH_M: f64 = 0.08;

/// Everything seen of one dialogue.
#[derive(Default)]
pub struct Seen {
    /// The world's truth when the run began (where the objects stood, the target, the query).
    pub truth: Option<SceneTruth>,
    /// The first grounding of the query with objects.
    pub grounding: Option<Box<GroundingResult>>,
    /// The camera frame last seen before the dialogue started: header and RGB-D payload.
    pub frame: Option<(CameraFrameHeader, Vec<u8>)>,
    /// The dialogue's events in order.
    pub events: Vec<DialogueEvent>,
    /// The controller's measured joint angles, one per controller state, in order.
    pub joints: Vec<JointSample>,
    /// Every motion the planner requested.
    pub motions: Vec<MotionRequest>,
    /// Where the world's objects are at the end.
    pub poses: Option<ObjectPoses>,
    /// The request as it was asked (the first query of the run).
    pub asked: Option<String>,
    /// A person asked, not the simulated user: what they meant is theirs, not the world's
    /// target, so the verdict says what was grasped and how far it rose, not whether it was
    /// the target.
    pub person: bool,
}

/// The arm's measured configuration in one controller state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointSample {
    /// The arm cycle it measured (robot time, 1 ms a cycle, whatever the host's clock).
    pub arm_seq: u64,
    /// When the controller published it, CLOCK_MONOTONIC ns.
    pub stamp_ns: u64,
    /// Measured joint angles, rad.
    pub q_rad: [f64; 7],
}

impl Seen {
    fn last(&self, kind: DialogueEventKind) -> Option<&DialogueEvent> {
        self.events.iter().rev().find(|e| e.kind() == Ok(kind))
    }

    /// The event that ended the dialogue.
    pub fn end(&self) -> Option<&DialogueEvent> {
        self.events
            .iter()
            .find(|e| e.kind().is_ok_and(DialogueEventKind::ends))
    }

    /// Questions asked.
    pub fn questions(&self) -> u32 {
        self.events.iter().map(|e| e.questions).max().unwrap_or(0)
    }

    /// The world object (index into the truth's objects) nearest `p_in_base`, within
    /// [`MATCH_M`].
    fn world_object(&self, p_in_base: [f64; 3]) -> Option<usize> {
        let t = self.truth.as_ref()?;
        nearest_xy(t.objects().iter().map(|o| o.position_in_base_m), p_in_base)
            .filter(|(_, d)| *d < MATCH_M)
            .map(|(k, _)| k)
    }

    /// The candidate of the first grounding whose centroid stands nearest `p_in_base` (x-y),
    /// within [`MATCH_M`].
    pub fn candidate_near(&self, p_in_base: [f64; 3]) -> Option<usize> {
        let g = self.grounding.as_ref()?;
        nearest_xy(g.objects().iter().map(|o| o.centroid_in_base_m), p_in_base)
            .filter(|(_, d)| *d < MATCH_M)
            .map(|(k, _)| k)
    }

    /// "#2 green": candidate `k` of the first grounding and its likeliest colour.
    pub fn candidate_label(&self, k: usize) -> String {
        self.grounding
            .as_ref()
            .and_then(|g| g.objects().get(k))
            .map_or(format!("#{k}"), |o| {
                let c = planner_proc::model::argmax(&o.color_prob).0;
                format!("#{k} {}", COLORS.get(c).copied().unwrap_or("?"))
            })
    }

    /// The world object the dialogue decided to grasp last.
    pub fn decided(&self) -> Option<usize> {
        let e = self.last(DialogueEventKind::Grasping)?;
        self.world_object(*e.centroid_in_base_m.get(e.object()?)?)
    }

    /// The world object the initial belief's argmax stands for (grasping on grounding alone).
    pub fn grounding_choice(&self) -> Option<usize> {
        let e = self
            .events
            .iter()
            .find(|e| e.kind() == Ok(DialogueEventKind::Started))?;
        let i = planner_proc::model::argmax(e.belief()).0;
        self.world_object(*e.centroid_in_base_m.get(i)?)
    }

    /// How far the target rose from where it stood, m.
    pub fn target_lift_m(&self) -> Option<f64> {
        self.lift_m(self.truth.as_ref()?.target as usize)
    }

    /// How far world object `k` (index into the truth's objects) rose from where it stood, m.
    fn lift_m(&self, k: usize) -> Option<f64> {
        let object = self.truth.as_ref()?.objects().get(k)?;
        let now = self
            .poses
            .as_ref()?
            .objects()
            .iter()
            .find(|p| p.id == object.id)?;
        Some(now.position_in_base_m[2] - object.position_in_base_m[2])
    }

    /// The request as asked: the first query seen, else the world's.
    pub fn asked(&self) -> &str {
        match (&self.asked, &self.truth) {
            (Some(a), _) => a,
            (None, Some(t)) => t.query.as_str(),
            (None, None) => "",
        }
    }

    /// The target rose in the gripper.
    pub fn succeeded(&self) -> bool {
        self.end()
            .is_some_and(|e| e.kind() == Ok(DialogueEventKind::Grasped))
            && self.target_lift_m().is_some_and(|l| l >= MIN_LIFT_M)
    }

    /// The verdict line: what was asked for, what was grasped, and whether it was the target
    /// (of the simulated user, who means the world's target; a person means what they mean, so
    /// their verdict says what was grasped and how far it rose).
    pub fn verdict(&self) -> String {
        let Some(t) = self.truth.as_ref() else {
            return "verdict: the world's truth was never seen".into();
        };
        let asked = self.asked();
        let target = t.target_object().map_or("?".into(), describe);
        let head = if self.person {
            format!("verdict: asked for \"{asked}\"")
        } else {
            format!("verdict: asked for \"{asked}\" (meaning the {target})")
        };
        let end = self.end();
        let decided = self.decided();
        let what = decided
            .and_then(|k| t.objects().get(k))
            .map_or_else(|| "an object it could not name".into(), describe);
        let body = match end.and_then(|e| e.kind().ok()) {
            Some(DialogueEventKind::Grasped) if self.person => {
                let lift = decided.and_then(|k| self.lift_m(k)).unwrap_or(0.0);
                let rose = if lift >= MIN_LIFT_M {
                    "which rose"
                } else {
                    "but it did not rise with the hand"
                };
                format!("grasped the {what}, {rose} ({lift:.2} m)")
            }
            Some(DialogueEventKind::Grasped) => {
                let lift = self.target_lift_m().unwrap_or(0.0);
                if self.succeeded() {
                    format!("grasped the {what}, the target, which rose {lift:.2} m")
                } else if decided == Some(t.target as usize) {
                    format!(
                        "grasped at the {what}, the target, but it did not rise with the hand ({lift:.2} m)"
                    )
                } else {
                    format!("grasped the {what}, NOT the target (which rose {lift:.2} m)")
                }
            }
            Some(kind) => format!(
                "nothing grasped ({kind:?}: {})",
                end.map_or("", |e| e.text.as_str())
            ),
            None => "the dialogue did not end".into(),
        };
        format!("{head}: {body}; {} question(s)", self.questions())
    }
}

/// Index of the point nearest `p` in the base's x-y plane, and its distance, m.
fn nearest_xy(points: impl Iterator<Item = [f64; 3]>, p: [f64; 3]) -> Option<(usize, f64)> {
    points
        .map(|q| (q[0] - p[0]).hypot(q[1] - p[1]))
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

/// "green apple".
pub fn describe(o: &TrueObject) -> String {
    match COLORS.get(usize::from(o.colors[0])) {
        Some(c) => format!("{c} {}", o.category.as_str()),
        None => o.category.as_str().to_owned(),
    }
}
