//! `igrasp eval`: the paper's Table III through the whole system ([`crate::eval`]).

use crate::cli_error::{CliError, Outcome, after_signal};
use crate::eval::EvalArgs;
use crate::eval::configurations::EvalConfigurations;

/// Runs the evaluation and prints its table and its JSON line, or writes the configurations
/// it would run (`--write-configurations`).
pub fn run(args: &EvalArgs) -> Result<Outcome, CliError> {
    if let Some(file) = &args.write_configurations {
        let configuration = crate::eval::chosen_configurations(args)?;
        EvalConfigurations {
            seed: args.seed,
            configuration,
        }
        .save(file)
        .map_err(crate::eval::EvalError::from)?;
        return Ok(Outcome::Done);
    }
    let bin_dir = super::binaries(args.bin_dir.clone())?;
    let interrupt = super::interrupt()?;
    let result = crate::eval::run(args, bin_dir, &interrupt).map(|(json, table)| {
        if let Some(t) = table {
            print!("{t}");
        }
        println!("{json}");
        Outcome::Done
    });
    after_signal(&interrupt, result.map_err(CliError::from))
}
