//! `igrasp arm status|point|home|stop|resume|recover`: the operator's commands to a running
//! controller ([`crate::arm_cli`]).

use crate::arguments::{ArgumentError, parse_point};
use crate::arm_cli::{ArmAction, ArmCliError};
use crate::cli_error::{CliError, Outcome, print_report};
use std::path::PathBuf;

/// The arguments of `igrasp arm`.
#[derive(clap::Args)]
pub struct ArmArgs {
    /// What to do.
    #[command(subcommand)]
    action: ArmCommand,
    /// TOML file overriding any subset of the defaults.
    #[arg(long, value_name = "FILE", global = true)]
    config: Option<PathBuf>,
    /// Print one JSON object on the last line (the only output format).
    #[arg(long, global = true)]
    json: bool,
}

#[derive(clap::Subcommand)]
enum ArmCommand {
    /// The controller's state: mode, fault, q, TCP, gripper.
    Status,
    /// Point at a base-frame position (the TCP 0.15 m above it, pointing down).
    Point {
        /// Position x,y,z in the base frame, m.
        #[arg(long, allow_hyphen_values = true)]
        at: String,
        /// Return once the request is sent.
        #[arg(long)]
        no_wait: bool,
        /// Fraction of the robot's speed limits (capped by the controller's configuration).
        #[arg(long, default_value_t = 0.3)]
        speed: f64,
    },
    /// Go to the home pose.
    Home {
        /// Return once the request is sent.
        #[arg(long)]
        no_wait: bool,
        /// Fraction of the robot's speed limits (capped by the controller's configuration).
        #[arg(long, default_value_t = 0.3)]
        speed: f64,
    },
    /// Stop: decelerate to rest, cancel every queued motion, and refuse motions until a resume.
    Stop,
    /// Leave a stop: motions are accepted again (the arm does not move).
    Resume,
    /// Leave a latched fault (clears the arm's reflex, then holds where the arm is).
    Recover,
}

/// Carries out the action and prints its report; `Failed` when the controller did not do it.
pub fn run(args: ArmArgs) -> Result<Outcome, CliError> {
    let config = igrasp_config::Config::load_for_process(args.config.as_deref())?;
    const SPEED: f64 = 0.3;
    let (action, wait, speed) = match args.action {
        ArmCommand::Status => (ArmAction::Status, true, SPEED),
        ArmCommand::Point { at, no_wait, speed } => (
            ArmAction::Point {
                at: parse_point(&at)?,
            },
            !no_wait,
            speed,
        ),
        ArmCommand::Home { no_wait, speed } => (ArmAction::Home, !no_wait, speed),
        ArmCommand::Stop => (ArmAction::Stop, true, SPEED),
        ArmCommand::Resume => (ArmAction::Resume, true, SPEED),
        ArmCommand::Recover => (ArmAction::Recover, true, SPEED),
    };
    if !(speed > 0.0 && speed <= 1.0) {
        return Err(ArgumentError::new("--speed", format!("{speed} is outside (0, 1]")).into());
    }
    let ipc = node::ipc::Ipc::open("igrasp_arm", &config.ipc).map_err(ArmCliError::from)?;
    let report = crate::arm_cli::run(&ipc, action, wait, speed, &config)?;
    Ok(print_report(&report.json, report.ok))
}
