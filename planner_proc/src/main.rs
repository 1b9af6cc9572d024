//! The planner process: runs the disambiguation dialogue of each query on its grounded scene.

use clap::Parser;
use core::time::Duration;
use node::LatencyReport;
use node::ipc::{IpcError, Publisher};
use node::process::{CommonArgs, Process, ProcessError, exit_with};
use planner_proc::{Dialogue, DialogueStep, Method, SceneSummary};
use shm_types::{
    DialogueAnswer, DialogueEvent, DialogueQuestion, GroundingResult, MotionRequest, MotionStatus,
    Query, Stage, monotonic_now_ns,
};
use std::process::ExitCode;

/// Attribute-guided disambiguation dialogue.
#[derive(Parser)]
#[command(version)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// How the robot disambiguates: Attr-POMDP or one of the paper's baselines.
    #[arg(long, value_enum, default_value = "attr")]
    method: Method,
}

/// Where a step's samples go.
struct Outputs {
    questions: Publisher<DialogueQuestion>,
    regroundings: Publisher<Query>,
    motions: Publisher<MotionRequest>,
    events: Publisher<DialogueEvent>,
}

impl Outputs {
    fn publish(&self, step: DialogueStep) -> Result<(), IpcError> {
        for e in &step.events {
            tracing::info!(
                query = e.query_id,
                questions = e.questions,
                object = ?e.object(),
                belief = ?e.belief().iter().map(|p| (p * 1000.0).round() / 1000.0).collect::<Vec<_>>(),
                "{:?} {}",
                e.kind(),
                e.text.as_str()
            );
            self.events.send(*e)?;
        }
        for q in [step.said, step.question].into_iter().flatten() {
            tracing::info!(question = q.question_id, "says: {}", q.text.as_str());
            self.questions.send(q)?;
        }
        if let Some(q) = step.reground {
            tracing::info!(revision = q.revision, "grounds again: {}", q.text.as_str());
            self.regroundings.send(q)?;
        }
        if let Some((object, asked)) = step.grasping {
            tracing::info!(object, questions = asked, "decided: grasp object {object}");
        }
        if let Some(m) = step.motion {
            self.motions.send(m)?;
        }
        Ok(())
    }
}

fn main() -> ExitCode {
    exit_with(run(&Args::parse()))
}

fn run(args: &Args) -> Result<(), ProcessError> {
    let p = Process::start("planner", &args.common)?;
    let mut queries = p.ipc.subscriber::<Query>()?;
    let mut groundings = p.ipc.subscriber::<GroundingResult>()?;
    let mut answers = p.ipc.subscriber::<DialogueAnswer>()?;
    let mut statuses = p.ipc.subscriber::<MotionStatus>()?;
    let out = Outputs {
        questions: p.ipc.publisher()?,
        regroundings: p.ipc.publisher()?,
        motions: p.ipc.publisher()?,
        events: p.ipc.publisher()?,
    };
    let mut dialogue = Dialogue::with_method(&p.config.planner, args.method, p.config.sim.seed)
        .map_err(|e| ProcessError::Other(e.to_string()))?;
    tracing::info!(method = args.method.name(), "dialogue");
    let mut perceived = LatencyReport::new("captured->perceived");
    let mut delivered = LatencyReport::new("perceived->planner");
    p.ready();

    while p.ipc.wait(Duration::from_millis(2)) {
        while let Some(query) = queries.receive()? {
            tracing::info!(
                query_id = query.query_id,
                revision = query.revision,
                text = query.text.as_str(),
                "query"
            );
            out.publish(dialogue.on_query(&query))?;
        }
        if let Some(g) = groundings.receive_latest()? {
            perceived.record(
                g.trail
                    .span_ns(Stage::Captured, Stage::Perceived)
                    .unwrap_or(0),
            );
            delivered.record_since(
                g.trail.at(Stage::Perceived).unwrap_or(0),
                monotonic_now_ns(),
            );
            let starts = !dialogue.is_running();
            let step = dialogue.on_grounding(&g, monotonic_now_ns());
            if starts && !step.is_empty() {
                tracing::info!(
                    query_id = g.query_id,
                    objects = g.n_objects,
                    "scene: {}",
                    SceneSummary::of(&g)
                );
            }
            out.publish(step)?;
        }
        while let Some(a) = answers.receive()? {
            tracing::info!(question = a.question_id, "heard: {}", a.text.as_str());
            out.publish(dialogue.on_answer(&a, monotonic_now_ns()))?;
        }
        while let Some(s) = statuses.receive()? {
            tracing::info!(request = s.request_id, state = ?s.state(), detail = s.detail.as_str(), "motion status");
            out.publish(dialogue.on_motion_status(&s, monotonic_now_ns()))?;
        }
        // The clock last: what already arrived is heard before a time-out fires.
        out.publish(dialogue.on_tick(monotonic_now_ns()))?;
    }
    tracing::info!(groundings = %groundings.gate(), answers = %answers.gate(), "stopped");
    tracing::info!("latency {perceived}");
    tracing::info!("latency {delivered}");
    Ok(())
}
