//! `sim user`: the simulated user ([`crate::SimulatedUser`]) as a process. It reads its target
//! from the world's truth, says its query, watches where the arm points and answers the robot's
//! questions, each after the configured delay.

use crate::SimulatedUser;
use core::time::Duration;
use node::process::{CommonArgs, Process, ProcessError};
use shm_types::{
    COLORS, DialogueAnswer, DialogueQuestion, GroundingResult, MotionRequest, PinholeCamera, Query,
    QuestionKind, SceneTruth, Stage, monotonic_now_ns,
};
use std::collections::VecDeque;

/// How the simulated user behaves.
#[derive(clap::Args)]
pub struct UserArgs {
    /// Seconds a person takes to answer.
    #[arg(long, default_value_t = 0.0)]
    answer_delay_s: f64,
    /// Say the query, then never answer (a person who walked away).
    #[arg(long)]
    mute: bool,
}

/// Runs the user until the process is asked to stop.
pub fn run(common: &CommonArgs, options: &UserArgs) -> Result<(), ProcessError> {
    if !(options.answer_delay_s.is_finite() && options.answer_delay_s >= 0.0) {
        return Err(ProcessError::Other(format!(
            "--answer-delay-s {} must be a non-negative number",
            options.answer_delay_s
        )));
    }
    let delay_ns = (options.answer_delay_s * 1e9) as u64;
    let p = Process::start("sim_user", common)?;
    let queries = p.ipc.publisher::<Query>()?;
    let answers = p.ipc.publisher::<DialogueAnswer>()?;
    let mut questions = p.ipc.subscriber::<DialogueQuestion>()?;
    let mut groundings = p.ipc.subscriber::<GroundingResult>()?;
    let mut truths = p.ipc.subscriber::<SceneTruth>()?;
    let mut motions = p.ipc.subscriber::<MotionRequest>()?;
    let c = &p.config;
    let camera = PinholeCamera::of(&crate::frame_header(&c.camera));
    p.ready();
    let truth = loop {
        if let Some(t) = truths.receive_latest()? {
            break t;
        }
        if !p.ipc.wait(Duration::from_millis(5)) {
            return Ok(());
        }
    };
    let size = (c.camera.width_px, c.camera.height_px);
    let mut user =
        SimulatedUser::in_scene(&truth, &camera, size, c.sim.user_reliability, c.sim.seed)
            .map_err(|e| ProcessError::Other(e.to_string()))?
            .describing(c.sim.user_description_rate);
    let mut query = Query {
        query_id: 1,
        text: truth.query,
        ..Default::default()
    };
    query.trail.stamp(Stage::Captured);
    queries.send(query)?;
    if let Some(target) = truth.target_object() {
        let color = COLORS.get(usize::from(target.colors[0])).unwrap_or(&"");
        tracing::info!(
            query = truth.query.as_str(),
            target = %format!("{color} {}", target.category.as_str()),
            "said"
        );
    }
    let mut latest: Option<GroundingResult> = None;
    // Answers being thought about: (due time, answer).
    let mut thinking: VecDeque<(u64, DialogueAnswer)> = VecDeque::new();
    while p.ipc.wait(Duration::from_millis(5)) {
        if let Some(g) = groundings.receive_latest()? {
            latest = Some(g);
        }
        while let Some(m) = motions.receive()? {
            user.see_motion(&m);
        }
        while let Some(question) = questions.receive()? {
            if question.kind() == Ok(QuestionKind::Inform) || options.mute {
                tracing::info!(said = question.text.as_str(), "heard");
                continue;
            }
            let answer = user.respond(&question, latest.as_ref());
            tracing::info!(
                question = question.text.as_str(),
                answer = answer.text.as_str(),
                "answers"
            );
            thinking.push_back((monotonic_now_ns() + delay_ns, answer));
        }
        while thinking
            .front()
            .is_some_and(|(due, _)| *due <= monotonic_now_ns())
        {
            if let Some((_, mut answer)) = thinking.pop_front() {
                // When the user answered: the next decision is timed from here.
                answer.trail.stamp(Stage::Asked);
                answers.send(answer)?;
            }
        }
    }
    tracing::info!(questions = %questions.gate(), "stopped");
    Ok(())
}
