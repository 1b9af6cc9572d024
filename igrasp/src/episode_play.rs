//! Plays episodes: a policy asks, the simulated user answers, until the policy grasps or the
//! question cap forces a grasp of x_b. Decision times are measured around each `decide`.

use hdrhistogram::Histogram;
use planner_proc::belief::Belief;
use planner_proc::model::{Action, Answer};
use planner_proc::policy::{History, Policy};
use planner_proc::prepared::PreparedEpisode;
use sim::SimulatedUser;
use std::time::Instant;

/// How one episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EpisodeOutcome {
    /// The object grasped.
    pub grasped: usize,
    /// Whether it was the target.
    pub correct: bool,
    /// Questions asked.
    pub questions: u32,
}

/// The user's answer to `action` in `episode`.
pub fn answer(
    user: &mut SimulatedUser,
    episode: &PreparedEpisode,
    action: Action,
) -> Option<Answer> {
    let yes_no = |user: &mut SimulatedUser, truth| {
        if user.noisy_confirm(truth) {
            Answer::Yes
        } else {
            Answer::No
        }
    };
    match action {
        Action::Grasp(_) => None,
        Action::AskAttribute(a) => Some(Answer::Value(
            user.noisy_value(episode.truth[a], episode.model.attributes[a].m),
        )),
        Action::AskPoint(i) => Some(yes_no(user, i == episode.target)),
        Action::Describe(i) => Some(yes_no(
            user,
            episode.describe_fits.get(i).copied().unwrap_or(false),
        )),
    }
}

/// Plays `episode` with `policy` and `user`; every decision's duration (ns) goes to `timing`.
pub fn play(
    policy: &mut dyn Policy,
    episode: &PreparedEpisode,
    user: &mut SimulatedUser,
    cap: u32,
    timing: &mut Histogram<u64>,
) -> EpisodeOutcome {
    policy.reset();
    let mut belief: Belief = episode.initial_belief;
    let mut history = History::default();
    loop {
        let start = Instant::now();
        let mut action = policy.decide(&episode.model, &belief, &history);
        timing.saturating_record(start.elapsed().as_nanos() as u64);
        if action.is_question() && history.questions >= cap {
            action = Action::Grasp(belief.best().0);
        }
        let Some(reply) = answer(user, episode, action) else {
            // Only a grasp goes unanswered.
            let grasped = if let Action::Grasp(g) = action {
                g
            } else {
                belief.best().0
            };
            return EpisodeOutcome {
                grasped,
                correct: grasped == episode.target,
                questions: history.questions,
            };
        };
        policy.observe(&episode.model, &mut belief, action, reply);
        history.questions += 1;
        if let Action::AskAttribute(a) = action {
            history.used_attributes |= 1 << a;
        }
    }
}

/// Summary of a benchmark run.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BenchReport {
    /// Method name.
    pub method: String,
    /// Episodes played.
    pub episodes: usize,
    /// Fraction grasped correctly.
    pub accuracy: f64,
    /// Mean questions per episode.
    pub mean_questions: f64,
    /// Median decision time, us.
    pub decision_us_p50: f64,
    /// 99th percentile decision time, us.
    pub decision_us_p99: f64,
    /// Longest decision, us.
    pub decision_us_max: f64,
}

/// Plays every episode and summarises.
pub fn bench(
    method: &str,
    policy: &mut dyn Policy,
    episodes: &[PreparedEpisode],
    user: &mut SimulatedUser,
    cap: u32,
) -> BenchReport {
    let mut timing =
        Histogram::<u64>::new_with_bounds(1, 3_600_000_000_000, 3).expect("static bounds");
    let (mut correct, mut questions) = (0usize, 0u64);
    for e in episodes {
        let outcome = play(policy, e, user, cap, &mut timing);
        correct += usize::from(outcome.correct);
        questions += u64::from(outcome.questions);
    }
    let n = episodes.len().max(1) as f64;
    let us = |ns: u64| ns as f64 / 1000.0;
    BenchReport {
        method: method.to_owned(),
        episodes: episodes.len(),
        accuracy: correct as f64 / n,
        mean_questions: questions as f64 / n,
        decision_us_p50: us(timing.value_at_quantile(0.5)),
        decision_us_p99: us(timing.value_at_quantile(0.99)),
        decision_us_max: us(timing.max()),
    }
}
