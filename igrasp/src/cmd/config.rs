//! `igrasp config`: the effective configuration as TOML.

use crate::cli_error::{CliError, Outcome};
use std::path::PathBuf;

/// The arguments of `igrasp config`.
#[derive(clap::Args)]
pub struct ConfigArgs {
    /// TOML file overriding any subset of the defaults.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
}

/// Prints the configuration the processes would run with.
pub fn run(args: &ConfigArgs) -> Result<Outcome, CliError> {
    let config = igrasp_config::Config::load_for_process(args.config.as_deref())?;
    print!("{}", config.to_toml());
    Ok(Outcome::Done)
}
