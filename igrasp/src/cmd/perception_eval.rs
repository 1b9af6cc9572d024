//! `igrasp perception-eval`: the perception pipeline scored against the synthetic world's truth.

use crate::cli_error::{CliError, Outcome};
use std::path::PathBuf;

/// The arguments of `igrasp perception-eval`.
#[derive(clap::Args)]
pub struct PerceptionEvalArgs {
    /// Scenes to render.
    #[arg(long, default_value_t = 50)]
    scenes: u64,
    /// Seed of the first scene.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// TOML file overriding any subset of the defaults (models, objectness parameters).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Print one JSON object on the last line (the only output format).
    #[arg(long)]
    json: bool,
}

/// Prints the scores as one JSON line.
pub fn run(args: &PerceptionEvalArgs) -> Result<Outcome, CliError> {
    let config = igrasp_config::Config::load_for_process(args.config.as_deref())?;
    let scores = crate::perception_eval::evaluate(&config, args.scenes, args.seed)?;
    println!("{}", scores.to_json());
    Ok(Outcome::Done)
}
