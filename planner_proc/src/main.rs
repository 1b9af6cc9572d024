//! The planner process: follows the query and the grounding of the scene.

use clap::Parser;
use core::time::Duration;
use planner_proc::SceneSummary;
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

fn run(args: &Args) -> Result<(), ProcessError> {
    let p = Process::start("planner", &args.common)?;
    let mut queries = p.ipc.subscriber::<Query>()?;
    let mut groundings = p.ipc.subscriber::<GroundingResult>()?;
    let mut answers = p.ipc.subscriber::<DialogueAnswer>()?;
    let mut statuses = p.ipc.subscriber::<MotionStatus>()?;
    // Opened now so that the services and their QoS exist from start-up; the dialogue policy that
    // publishes on them is issue 3.
    let _questions = p.ipc.publisher::<DialogueQuestion>()?;
    let _motions = p.ipc.publisher::<MotionRequest>()?;
    let mut summarised_query = None;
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
        let grounding = groundings.receive_latest()?;
        if let Some(g) = &grounding {
            perceived.record(
                g.trail
                    .span_ns(Stage::Captured, Stage::Perceived)
                    .unwrap_or(0),
            );
            delivered.record_since(
                g.trail.at(Stage::Perceived).unwrap_or(0),
                monotonic_now_ns(),
            );
        }
        if let Some(g) = grounding
            && g.query_id != 0
            && summarised_query != Some(g.query_id)
        {
            summarised_query = Some(g.query_id);
            let latency_us = g
                .trail
                .span_ns(Stage::Captured, Stage::Perceived)
                .map(|ns| ns / 1000);
            tracing::info!(
                query_id = g.query_id,
                objects = g.n_objects,
                ?latency_us,
                "scene: {}",
                SceneSummary::of(&g)
            );
        }
        while let Some(a) = answers.receive()? {
            tracing::info!(question = a.question_id, text = a.text.as_str(), "answer");
        }
        while let Some(s) = statuses.receive()? {
            tracing::info!(request = s.request_id, state = ?s.state(), detail = s.detail.as_str(), "motion status");
        }
    }
    tracing::info!(groundings = %groundings.gate(), answers = %answers.gate(), "stopped");
    tracing::info!("latency {perceived}");
    tracing::info!("latency {delivered}");
    Ok(())
}
