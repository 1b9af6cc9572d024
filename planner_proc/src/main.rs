//! The planner process: runs the disambiguation dialogue of each query on its grounded scene.

use clap::Parser;
use core::time::Duration;
use planner_proc::{Dialogue, DialogueStep, SceneSummary};
use shm_types::ipc::{IpcError, Publisher};
use shm_types::process::{CommonArgs, Process, ProcessError, exit_with};
use shm_types::{
    DialogueAnswer, DialogueQuestion, GroundingResult, LatencyReport, MotionRequest, MotionStatus,
    Query, Stage, monotonic_now_ns,
};
use std::process::ExitCode;

/// Attribute-guided disambiguation dialogue.
#[derive(Parser)]
#[command(version)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
}

fn main() -> ExitCode {
    exit_with(run(&Args::parse()))
}

fn publish(
    step: DialogueStep,
    questions: &Publisher<DialogueQuestion>,
    motions: &Publisher<MotionRequest>,
) -> Result<(), IpcError> {
    if let Some(q) = step.question {
        tracing::info!(question = q.question_id, "asks: {}", q.text.as_str());
        questions.send(q)?;
    }
    if let Some((object, asked)) = step.finished {
        tracing::info!(
            object,
            questions = asked,
            "decided: grasp object {object} after {asked} questions"
        );
    }
    if let Some(m) = step.motion {
        motions.send(m)?;
    }
    Ok(())
}

fn run(args: &Args) -> Result<(), ProcessError> {
    let p = Process::start("planner", &args.common)?;
    let mut queries = p.ipc.subscriber::<Query>()?;
    let mut groundings = p.ipc.subscriber::<GroundingResult>()?;
    let mut answers = p.ipc.subscriber::<DialogueAnswer>()?;
    let mut statuses = p.ipc.subscriber::<MotionStatus>()?;
    let questions = p.ipc.publisher::<DialogueQuestion>()?;
    let motions = p.ipc.publisher::<MotionRequest>()?;
    let mut dialogue =
        Dialogue::new(&p.config.planner).map_err(|e| ProcessError::Other(e.to_string()))?;
    let mut perceived = LatencyReport::new("captured->perceived");
    let mut delivered = LatencyReport::new("perceived->planner");
    p.ready();

    while p.ipc.wait(Duration::from_millis(2)) {
        if let Some(query) = queries.receive_latest()? {
            tracing::info!(
                query_id = query.query_id,
                text = query.text.as_str(),
                "query"
            );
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
            let step = dialogue.on_grounding(&g);
            if step != DialogueStep::default() {
                tracing::info!(
                    query_id = g.query_id,
                    objects = g.n_objects,
                    "scene: {}",
                    SceneSummary::of(&g)
                );
            }
            publish(step, &questions, &motions)?;
        }
        while let Some(a) = answers.receive()? {
            tracing::info!(question = a.question_id, "heard: {}", a.text.as_str());
            publish(dialogue.on_answer(&a), &questions, &motions)?;
        }
        while let Some(s) = statuses.receive()? {
            tracing::info!(request = s.request_id, state = ?s.state(), detail = s.detail.as_str(), "motion status");
            publish(dialogue.on_motion_status(&s), &questions, &motions)?;
        }
    }
    tracing::info!(groundings = %groundings.gate(), answers = %answers.gate(), "stopped");
    tracing::info!("latency {perceived}");
    tracing::info!("latency {delivered}");
    Ok(())
}
