//! `igrasp hil`: the controller against the fake arm process ([`crate::hil`]).

use crate::cli_error::{CliError, Outcome, after_signal, print_report};
use crate::hil::HilArgs;

/// Runs the hardware-in-the-loop check and prints its report (and its latency plot).
pub fn run(args: &HilArgs) -> Result<Outcome, CliError> {
    let options = args.options(super::binaries(args.bin_dir.clone())?)?;
    let interrupt = super::interrupt()?;
    let result = crate::hil::run(&options, &interrupt)
        .map_err(CliError::from)
        .and_then(|report| {
            if let Some(file) = &args.plot {
                crate::latency_plot::write_svg(file, &report.json).map_err(|source| {
                    CliError::Plot {
                        file: file.clone(),
                        source,
                    }
                })?;
            }
            Ok(print_report(&report.json, report.ok))
        });
    after_signal(&interrupt, result)
}
