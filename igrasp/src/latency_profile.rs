//! `igrasp profile`: the whole system for N episodes, every sample's latency trail collected:
//! frame -> grounding, grounding -> decision, decision -> motion start, question -> answer,
//! motion start -> done, and the 1 kHz loop's jitter. p50 / p99 / max per stage, and the raw
//! trail as CSV (`episode,stage,latency_ns`).

use node::ipc::{Ipc, IpcError, Subscriber};
use shm_types::{
    ArmState, DialogueEvent, DialogueEventKind, DialogueQuestion, GroundingResult, MotionRequest,
    MotionState, MotionStatus, Stage,
};

/// The stages of the profile, in pipeline order.
pub const STAGES: [&str; 7] = [
    "frame->grounding",
    "grounding->decision",
    "answer->decision",
    "decision->motion start",
    "question->answer",
    "motion start->done",
    "1 kHz loop jitter",
];

/// Indices into [`STAGES`].
const FRAME_GROUNDING: usize = 0;
const GROUNDING_DECISION: usize = 1;
const ANSWER_DECISION: usize = 2;
const DECISION_MOTION: usize = 3;
const QUESTION_ANSWER: usize = 4;
const MOTION_DONE: usize = 5;
const LOOP_JITTER: usize = 6;

/// One latency of one sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TrailSample {
    /// Index into [`STAGES`].
    pub stage: usize,
    /// The latency, ns.
    pub ns: u64,
}

/// Collects the trails of one episode from its samples.
pub struct TrailCollector {
    groundings: Subscriber<GroundingResult>,
    questions: Subscriber<DialogueQuestion>,
    motions: Subscriber<MotionRequest>,
    statuses: Subscriber<MotionStatus>,
    states: Subscriber<ArmState>,
    events: Subscriber<DialogueEvent>,
    asked_ns: Option<u64>,
    last_state: Option<(u64, u64)>,
    /// (request id, when its motion started, ns).
    started: Vec<(u64, u64)>,
    /// Everything measured so far.
    pub samples: Vec<TrailSample>,
}

impl TrailCollector {
    /// Subscribes on `ipc`.
    pub fn open(ipc: &Ipc) -> Result<Self, IpcError> {
        Ok(Self {
            groundings: ipc.subscriber()?,
            questions: ipc.subscriber()?,
            motions: ipc.subscriber()?,
            statuses: ipc.subscriber()?,
            states: ipc.subscriber()?,
            events: ipc.subscriber()?,
            asked_ns: None,
            last_state: None,
            started: Vec::new(),
            samples: Vec::new(),
        })
    }

    fn push(&mut self, stage: usize, ns: Option<u64>) {
        if let Some(ns) = ns {
            self.samples.push(TrailSample { stage, ns });
        }
    }

    /// Reads what arrived.
    pub fn poll(&mut self) -> Result<(), IpcError> {
        while let Some(g) = self.groundings.receive()? {
            self.push(
                FRAME_GROUNDING,
                g.trail.span_ns(Stage::Captured, Stage::Perceived),
            );
        }
        // A decision is timed from what it was made on: the answer it follows (its trail then
        // carries the answer's stamp), else the grounding.
        let decision = |t: &shm_types::LatencyTrail| match t.at(Stage::Asked) {
            Some(_) => (ANSWER_DECISION, t.span_ns(Stage::Asked, Stage::Decided)),
            None => (
                GROUNDING_DECISION,
                t.span_ns(Stage::Perceived, Stage::Decided),
            ),
        };
        while let Some(q) = self.questions.receive()? {
            let (stage, ns) = decision(&q.trail);
            self.push(stage, ns);
        }
        while let Some(m) = self.motions.receive()? {
            let (stage, ns) = decision(&m.trail);
            self.push(stage, ns);
        }
        while let Some(s) = self.statuses.receive()? {
            match s.state() {
                Ok(MotionState::Running) => {
                    let ns = s.trail.span_ns(Stage::Decided, Stage::MotionStarted);
                    self.push(DECISION_MOTION, ns);
                    if let Some(at) = s.trail.at(Stage::MotionStarted) {
                        self.started.push((s.request_id, at));
                    }
                }
                Ok(MotionState::Done) => {
                    let started = self.started.iter().find(|(id, _)| *id == s.request_id);
                    let ns = started
                        .zip(s.trail.at(Stage::MotionDone))
                        .map(|((_, from), to)| to.saturating_sub(*from));
                    self.push(MOTION_DONE, ns);
                }
                _ => {}
            }
        }
        while let Some(e) = self.events.receive()? {
            match e.kind() {
                Ok(DialogueEventKind::Asked) => self.asked_ns = Some(e.time_ns),
                Ok(DialogueEventKind::Heard | DialogueEventKind::Regrounding) => {
                    let asked = self.asked_ns.take();
                    self.push(QUESTION_ANSWER, asked.map(|a| e.time_ns.saturating_sub(a)));
                }
                _ => {}
            }
        }
        while let Some(s) = self.states.receive()? {
            // Consecutive states only: the gap from the 1 ms period is the loop's jitter.
            if let Some((seq, at)) = self.last_state
                && s.seq == seq + 1
            {
                let dt = s.published_ns.saturating_sub(at);
                self.push(LOOP_JITTER, Some(dt.abs_diff(1_000_000)));
            }
            self.last_state = Some((s.seq, s.published_ns));
        }
        Ok(())
    }
}

/// p50, p99 and max of `ns`, in µs (NaN when empty).
pub fn percentiles_us(ns: &mut [u64]) -> (f64, f64, f64) {
    if ns.is_empty() {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    ns.sort_unstable();
    let at = |q: f64| ns[((ns.len() - 1) as f64 * q).round() as usize] as f64 / 1e3;
    (at(0.5), at(0.99), at(1.0))
}

/// The markdown table of the stages, and the JSON object of the same figures.
pub fn summarise(samples: &[(usize, TrailSample)]) -> (String, serde_json::Value) {
    let mut table = String::from(
        "| stage | samples | p50 (µs) | p99 (µs) | max (µs) |\n|---|---|---|---|---|\n",
    );
    let mut json = serde_json::Map::new();
    for (k, name) in STAGES.iter().enumerate() {
        let mut ns: Vec<u64> = samples
            .iter()
            .filter(|(_, s)| s.stage == k)
            .map(|(_, s)| s.ns)
            .collect();
        let n = ns.len();
        let (p50, p99, max) = percentiles_us(&mut ns);
        table.push_str(&format!(
            "| {name} | {n} | {p50:.1} | {p99:.1} | {max:.1} |\n"
        ));
        json.insert(
            (*name).to_owned(),
            serde_json::json!({"samples": n, "p50_us": p50, "p99_us": p99, "max_us": max}),
        );
    }
    (table, serde_json::Value::Object(json))
}

/// The raw trail as CSV.
pub fn csv(samples: &[(usize, TrailSample)]) -> String {
    let mut out = String::from("episode,stage,latency_ns\n");
    for (episode, s) in samples {
        out.push_str(&format!("{episode},{},{}\n", STAGES[s.stage], s.ns));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_and_tables_of_known_samples() {
        let mut ns: Vec<u64> = (1..=100).map(|k| k * 1000).collect();
        assert_eq!(percentiles_us(&mut ns), (51.0, 99.0, 100.0));
        let samples: Vec<(usize, TrailSample)> = (0..10)
            .map(|k| {
                (
                    k / 5,
                    TrailSample {
                        stage: QUESTION_ANSWER,
                        ns: 1_000_000 * (k as u64 + 1),
                    },
                )
            })
            .collect();
        let (table, json) = summarise(&samples);
        assert!(
            table.contains("| question->answer | 10 | 6000.0 | 10000.0 | 10000.0 |"),
            "{table}"
        );
        assert_eq!(json["question->answer"]["samples"], 10);
        assert_eq!(json["frame->grounding"]["samples"], 0);
        let csv = csv(&samples);
        assert_eq!(csv.lines().count(), 11);
        assert!(csv.contains("1,question->answer,10000000"));
    }
}
