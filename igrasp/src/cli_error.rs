//! How a subcommand ends, and the one place that turns that into the launcher's exit status:
//! 0 done, 1 the run, the robot or the machine failed (a process, the IPC, a file that cannot be
//! written), 2 the input was wrong (arguments, configuration, the files read), 128 + the
//! signal's number when SIGINT or SIGTERM ended a long run.

use crate::interrupt::Interrupt;
use std::path::PathBuf;
use std::process::ExitCode;

/// A subcommand that ran to its end.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// It did what was asked.
    Done,
    /// It ran, and its report (already printed) says something failed.
    Failed,
    /// A signal ended it early, with this exit status (what it had done is printed).
    Signalled(u8),
}

/// Why a subcommand could not do what was asked.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// A command-line argument.
    #[error(transparent)]
    Argument(#[from] crate::arguments::ArgumentError),
    /// Arguments that do not go together.
    #[error("{0}")]
    Conflict(&'static str),
    /// The configuration.
    #[error(transparent)]
    Config(#[from] igrasp_config::ConfigError),
    /// A file or folder of the run could not be written.
    #[error("{}: {source}", path.display())]
    Write {
        /// The file or folder.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The process binaries are neither in `--bin-dir` nor beside the launcher.
    #[error("cannot locate the process binaries; pass --bin-dir")]
    NoBinaries,
    /// SIGINT or SIGTERM cannot be handled.
    #[error("cannot handle SIGINT and SIGTERM: {0}")]
    Signals(std::io::Error),
    /// The backend's loopback ports.
    #[error("--backend {backend}: no free loopback port: {source}")]
    NoLoopbackPort {
        /// The backend.
        backend: &'static str,
        /// The OS error.
        source: std::io::Error,
    },
    /// A process of the run could not start.
    #[error(transparent)]
    Launch(#[from] crate::supervisor::LaunchError),
    /// A process of the run died and ended it.
    #[error("failed: process {name} ended the run with {status}")]
    ProcessFailed {
        /// The process.
        name: &'static str,
        /// How it ended.
        status: String,
    },
    /// `igrasp arm`.
    #[error(transparent)]
    Arm(#[from] crate::arm_cli::ArmCliError),
    /// `igrasp eval` and `igrasp profile`.
    #[error(transparent)]
    Eval(#[from] crate::eval::EvalError),
    /// `igrasp hil`.
    #[error(transparent)]
    Hil(#[from] crate::hil::HilError),
    /// `igrasp hil --plot`.
    #[error("{}: {source}", file.display())]
    Plot {
        /// The picture.
        file: PathBuf,
        /// Why it could not be drawn.
        source: crate::latency_plot::PlotError,
    },
    /// `igrasp model`.
    #[error(transparent)]
    Model(#[from] crate::model_report::ModelReportError),
    /// `igrasp perception-eval`.
    #[error(transparent)]
    Perception(#[from] crate::perception_eval::PerceptionEvalError),
    /// A long run's error after a signal asked it to stop: the signal's status wins.
    #[error("{error}")]
    Signalled {
        /// The error.
        error: Box<CliError>,
        /// 128 + the signal's number.
        status: u8,
    },
}

impl CliError {
    /// The exit status this error ends the launcher with.
    pub fn exit_code(&self) -> ExitCode {
        ExitCode::from(match self {
            CliError::Argument(_)
            | CliError::Conflict(_)
            | CliError::Config(_)
            | CliError::Eval(_)
            | CliError::Model(_)
            | CliError::Perception(_) => 2,
            CliError::NoBinaries
            | CliError::Signals(_)
            | CliError::NoLoopbackPort { .. }
            | CliError::Write { .. }
            | CliError::Launch(_)
            | CliError::ProcessFailed { .. }
            | CliError::Arm(_)
            | CliError::Hil(_)
            | CliError::Plot { .. } => 1,
            CliError::Signalled { status, .. } => *status,
        })
    }
}

impl Outcome {
    /// `Done` when `ok`, else `Failed`.
    pub fn of(ok: bool) -> Self {
        if ok { Outcome::Done } else { Outcome::Failed }
    }

    /// The exit status.
    pub fn exit_code(self) -> ExitCode {
        match self {
            Outcome::Done => ExitCode::SUCCESS,
            Outcome::Failed => ExitCode::FAILURE,
            Outcome::Signalled(status) => ExitCode::from(status),
        }
    }
}

/// `result`, with the status of the signal that `interrupt` caught, if any, in its place.
pub fn after_signal(
    interrupt: &Interrupt,
    result: Result<Outcome, CliError>,
) -> Result<Outcome, CliError> {
    match (interrupt.exit_code(), result) {
        (None, result) => result,
        (Some(status), Ok(_)) => Ok(Outcome::Signalled(status)),
        (Some(status), Err(error)) => Err(CliError::Signalled {
            error: Box::new(error),
            status,
        }),
    }
}

/// Prints the report's JSON line on stdout; `Done` when `ok`.
pub fn print_report(json: &serde_json::Value, ok: bool) -> Outcome {
    println!("{json}");
    Outcome::of(ok)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_signal_takes_the_place_of_the_outcome_and_of_the_error() {
        let quiet = Interrupt::unregistered();
        assert_eq!(
            after_signal(&quiet, Ok(Outcome::Failed)).unwrap(),
            Outcome::Failed
        );
        let caught = Interrupt::unregistered();
        caught.raise(signal_hook::consts::SIGTERM);
        assert_eq!(
            after_signal(&caught, Ok(Outcome::Done)).unwrap(),
            Outcome::Signalled(143)
        );
        let e = after_signal(&caught, Err(CliError::NoBinaries)).unwrap_err();
        assert_eq!(e.to_string(), CliError::NoBinaries.to_string());
        assert_eq!(e.exit_code(), ExitCode::from(143));
        assert_eq!(CliError::NoBinaries.exit_code(), ExitCode::FAILURE);
    }
}
