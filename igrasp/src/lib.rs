//! # igrasp
//!
//! The launcher and command line of the igrasp system: `igrasp run --profile demo` starts the
//! processes of a profile ([`Profile`]), prefixes their logs with their names, stops them all on
//! Ctrl-C, and when one dies stops the rest and exits non-zero naming it ([`supervisor`]);
//! `igrasp arm ...` checks and moves the arm through a running controller ([`arm_cli`]).

pub mod arm_backend;
pub mod arm_cli;
pub mod episode_play;
pub mod eval;
pub mod eval_configurations;
pub mod eval_record;
pub mod eval_run;
pub mod hil;
pub mod hil_driver;
pub mod interrupt;
pub mod latency_plot;
pub mod latency_profile;
pub mod model_report;
pub mod perception_eval;
pub mod profile;
pub mod run_pictures;
#[cfg(feature = "rerun")]
pub mod run_recording;
pub mod run_watch;
pub mod supervisor;
pub mod terminal_user;

pub use profile::{ProcessSpec, Profile};
pub use supervisor::{LaunchError, ProcessExit, RunReport, SupervisorConfig};
