//! `disambig`: generate episodes, benchmark the disambiguation methods on them, print Q-values.

use clap::{Parser, Subcommand};
use igrasp::episode_play::bench;
use igrasp_config::Config;
use node::process::CommonArgs;
use planner_proc::episode::{Episode, parse_episodes};
use planner_proc::generator::{Ambiguity, GeneratorConfig, generate, initial_accuracy};
use planner_proc::policy::Method;
use planner_proc::{AttrPomdp, PreparedEpisode};
use serde_json::json;
use sim::SimulatedUser;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Attribute-guided disambiguation: episodes, benchmark, Q-values.
#[derive(Parser)]
#[command(version)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Write synthetic episodes (JSON lines).
    Gen {
        /// Number of episodes.
        #[arg(long)]
        episodes: usize,
        /// Seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Output file.
        #[arg(long)]
        out: PathBuf,
        /// Objects per episode: "8..10" (inclusive) or one number.
        #[arg(long, default_value = "8..10", value_parser = parse_range)]
        objects: (usize, usize),
        /// Score ambiguity.
        #[arg(long, value_enum, default_value = "mixed")]
        ambiguity: Ambiguity,
    },
    /// Play every episode with one method and a simulated user.
    Bench {
        /// Episodes file (JSON lines).
        #[arg(long)]
        episodes: PathBuf,
        /// Method.
        #[arg(long, value_enum)]
        method: Method,
        /// Seed of the user's noise and of RandAsk.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Probability that the user answers wrongly (default: 1 - sim.user_reliability).
        #[arg(long)]
        user_noise: Option<f64>,
        /// Print the summary as one JSON object on the last line.
        #[arg(long)]
        json: bool,
    },
    /// Q-values of Attr-POMDP's actions at the first episode's initial belief.
    Qvalues {
        /// Episodes file (JSON lines).
        #[arg(long)]
        episodes: PathBuf,
        /// Search depth (default: planner.depth).
        #[arg(long)]
        depth: Option<u32>,
        /// Print one JSON object on the last line.
        #[arg(long)]
        json: bool,
    },
}

fn parse_range(s: &str) -> Result<(usize, usize), String> {
    let bad = || {
        format!(
            "{s:?} is not N or N..M with 1 <= N <= M <= {}",
            shm_types::MAX_OBJECTS
        )
    };
    let (lo, hi) = match s.split_once("..") {
        Some((a, b)) => (
            a.trim().parse().map_err(|_| bad())?,
            b.trim_start_matches('=')
                .trim()
                .parse()
                .map_err(|_| bad())?,
        ),
        None => {
            let n = s.trim().parse().map_err(|_| bad())?;
            (n, n)
        }
    };
    if lo == 0 || lo > hi || hi > shm_types::MAX_OBJECTS {
        return Err(bad());
    }
    Ok((lo, hi))
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("disambig: {e}");
            ExitCode::from(2)
        }
    }
}

fn load(path: &Path, config: &Config) -> Result<Vec<(Episode, PreparedEpisode)>, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    let episodes = parse_episodes(
        &path.display().to_string(),
        &text,
        &config.planner.attributes,
    )
    .map_err(|e| e.to_string())?;
    episodes
        .into_iter()
        .map(|e| {
            PreparedEpisode::new(&e, &config.planner)
                .map(|p| (e, p))
                .map_err(|e| e.to_string())
        })
        .collect()
}

fn run(args: &Args) -> Result<(), String> {
    let config =
        Config::load_for_process(args.common.config.as_deref()).map_err(|e| e.to_string())?;
    match &args.command {
        Command::Gen {
            episodes,
            seed,
            out,
            objects,
            ambiguity,
        } => {
            let generated = generate(&GeneratorConfig {
                episodes: *episodes,
                objects: *objects,
                ambiguity: *ambiguity,
                seed: *seed,
            });
            let mut text = String::new();
            for e in &generated {
                text.push_str(&e.to_json_line());
                text.push('\n');
            }
            std::fs::write(out, text)
                .map_err(|e| format!("{}: cannot write: {e}", out.display()))?;
            println!(
                "wrote {} episodes to {} (initial accuracy {:.3})",
                generated.len(),
                out.display(),
                initial_accuracy(&generated)
            );
        }
        Command::Bench {
            episodes,
            method,
            seed,
            user_noise,
            json,
        } => {
            let prepared: Vec<PreparedEpisode> = load(episodes, &config)?
                .into_iter()
                .map(|(_, p)| p)
                .collect();
            let noise = user_noise.unwrap_or(1.0 - config.sim.user_reliability);
            if !(0.0..=1.0).contains(&noise) {
                return Err(format!("--user-noise {noise} is outside [0, 1]"));
            }
            let mut user = SimulatedUser::new(sim::TargetTruth::new(0, 0), 1.0 - noise, *seed);
            let mut policy = method.policy(&config.planner, *seed);
            let report = bench(
                method.name(),
                policy.as_mut(),
                &prepared,
                &mut user,
                config.planner.question_cap,
            );
            println!(
                "{}: {} episodes, accuracy {:.4}, {:.3} questions, decision p50 {:.2} us, p99 {:.2} us, max {:.2} us",
                report.method,
                report.episodes,
                report.accuracy,
                report.mean_questions,
                report.decision_us_p50,
                report.decision_us_p99,
                report.decision_us_max
            );
            if *json {
                println!(
                    "{}",
                    serde_json::to_string(&report).map_err(|e| e.to_string())?
                );
            }
        }
        Command::Qvalues {
            episodes,
            depth,
            json,
        } => {
            let (_, first) = load(episodes, &config)?
                .into_iter()
                .next()
                .ok_or("no episodes")?;
            let mut planner = AttrPomdp::new(&config.planner);
            if let Some(d) = depth {
                if !(0..=6).contains(d) {
                    return Err(format!("--depth {d} is outside [0, 6]"));
                }
                planner = planner.with_depth(*d);
            }
            let q = planner.q_values(&first.model, &first.initial_belief, 0);
            let mut actions = vec![json!({"action": "grasp", "object": q.grasp.0, "q": q.grasp.1})];
            for (a, attribute) in config.planner.attributes.iter().enumerate() {
                if let Some(value) = q.ask_attribute[a] {
                    actions.push(json!({"action": format!("ask_{}", attribute.name), "q": value}));
                }
            }
            actions
                .push(json!({"action": "ask_point", "object": q.ask_point.0, "q": q.ask_point.1}));
            let out = json!({"belief": first.initial_belief.probabilities(), "actions": actions});
            if *json {
                println!("{out}");
            } else {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&out).map_err(|e| e.to_string())?
                );
            }
        }
    }
    Ok(())
}
