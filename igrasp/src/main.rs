//! `igrasp`: the launcher and command line of the system ([`igrasp::cmd`]).

use clap::Parser;
use std::process::ExitCode;

/// Interactive, language-guided grasping with attribute-guided disambiguation.
#[derive(Parser)]
#[command(version)]
struct Args {
    #[command(subcommand)]
    command: igrasp::cmd::Command,
}

fn main() -> ExitCode {
    match Args::parse().command.run() {
        Ok(outcome) => outcome.exit_code(),
        Err(e) => {
            eprintln!("[igrasp] {e}");
            e.exit_code()
        }
    }
}
