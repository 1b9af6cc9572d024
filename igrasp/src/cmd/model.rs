//! `igrasp model`: the kinematics and dynamics of an arm URDF at one configuration.

use crate::cli_error::{CliError, Outcome};
use crate::model_report::{model_report, parse_q};
use std::path::PathBuf;

/// The arguments of `igrasp model`.
#[derive(clap::Args)]
pub struct ModelArgs {
    /// The URDF (default: the project's config/panda.urdf).
    #[arg(long, value_name = "FILE")]
    urdf: Option<PathBuf>,
    /// Joint angles q1,...,q7, rad.
    #[arg(long, allow_hyphen_values = true)]
    q: String,
    /// The link whose frame is the TCP.
    #[arg(long, default_value = robot_model::PANDA.tcp_link)]
    tcp_link: String,
    /// Print one JSON object on the last line (the only output format).
    #[arg(long)]
    json: bool,
}

/// Prints the report as one JSON line.
pub fn run(args: &ModelArgs) -> Result<Outcome, CliError> {
    let q = parse_q(&args.q)?;
    let report = model_report(args.urdf.as_deref(), &args.tcp_link, &q)?;
    println!("{report}");
    Ok(Outcome::Done)
}
