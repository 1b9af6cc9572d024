//! `igrasp profile`: the whole system's latency, stage by stage ([`crate::eval::profile`]).

use crate::cli_error::{CliError, Outcome, after_signal};
use crate::eval::ProfileArgs;

/// Runs the profile and prints its table and its JSON line.
pub fn run(args: &ProfileArgs) -> Result<Outcome, CliError> {
    let bin_dir = super::binaries(args.bin_dir.clone())?;
    let interrupt = super::interrupt()?;
    let result = crate::eval::profile(args, bin_dir, &interrupt).map(|(table, json)| {
        print!("{table}");
        println!("{json}");
        Outcome::Done
    });
    after_signal(&interrupt, result.map_err(CliError::from))
}
