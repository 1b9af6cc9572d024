//! The launcher's subcommands, one module each: its arguments and what it does with them,
//! ending in an [`Outcome`] or a [`CliError`] (whose exit status is chosen in one place,
//! [`crate::cli_error`]).

pub mod arm;
pub mod config;
pub mod eval;
pub mod hil;
pub mod model;
pub mod perception_eval;
pub mod profile;
pub mod run;

use crate::cli_error::{CliError, Outcome};
use crate::interrupt::Interrupt;
use std::path::PathBuf;

/// A subcommand.
#[derive(clap::Subcommand)]
pub enum Command {
    /// Start the processes of a profile and supervise them until Ctrl-C.
    Run(run::RunArgs),
    /// Kinematics and dynamics of an arm URDF at one configuration.
    Model(model::ModelArgs),
    /// Check and move the arm through a running controller (same config and IGRASP_IPC_PREFIX).
    Arm(arm::ArmArgs),
    /// Hardware in the loop: start the controller and the fake arm, point at random free spots
    /// of the table, grasp seeded objects, and report the arm's and the controller's figures.
    /// Exit 0 only when the run completed without a reflex.
    Hil(crate::hil::HilArgs),
    /// The paper's Table III on the fake robot: seeded configurations (8-10 objects, a target,
    /// an ambiguous query) each run through the whole system with the simulated user; success
    /// is the target lifted in the gripper. Progress on stderr, one JSON object last.
    Eval(crate::eval::EvalArgs),
    /// Latency profile of the whole system over N episodes on the real-time clock: every
    /// sample's trail (frame -> grounding -> decision -> motion start -> done, question ->
    /// answer, the 1 kHz loop's jitter), p50 / p99 / max per stage, the raw trail as CSV.
    Profile(crate::eval::ProfileArgs),
    /// Print the effective configuration as TOML.
    Config(config::ConfigArgs),
    /// Render seeded scenes with queries, run the perception pipeline on their colour and depth
    /// alone, and score it against the ground truth (objectness, colour, grounding, latency).
    PerceptionEval(perception_eval::PerceptionEvalArgs),
}

impl Command {
    /// Runs the subcommand.
    pub fn run(self) -> Result<Outcome, CliError> {
        match self {
            Command::Run(args) => run::run(args),
            Command::Model(args) => model::run(&args),
            Command::Arm(args) => arm::run(args),
            Command::Hil(args) => hil::run(&args),
            Command::Eval(args) => eval::run(&args),
            Command::Profile(args) => profile::run(&args),
            Command::Config(args) => config::run(&args),
            Command::PerceptionEval(args) => perception_eval::run(&args),
        }
    }
}

/// Where the process binaries are: `bin_dir`, else beside the launcher.
fn binaries(bin_dir: Option<PathBuf>) -> Result<PathBuf, CliError> {
    bin_dir
        .or_else(crate::supervisor::own_bin_dir)
        .ok_or(CliError::NoBinaries)
}

/// SIGINT and SIGTERM handled from now on: a long run stops between its steps.
fn interrupt() -> Result<Interrupt, CliError> {
    Interrupt::register().map_err(CliError::Signals)
}
