//! # igrasp
//!
//! The launcher and command line of the igrasp system. Each subcommand is a module of [`cmd`]
//! (its arguments and what it does), ending in an [`Outcome`] or a [`CliError`] whose exit
//! status [`cli_error`] chooses. What they do lives beside them:
//!
//! - [`supervisor`] starts a [`Profile`]'s processes ([`process_profile`]), prefixes their logs
//!   and stops them all;
//!   [`run_config`] is what every run shares about their configuration and judgement.
//! - [`watch`] watches a running system from outside (what it saw, [`watch::seen`]) for the
//!   verdict, the pictures and the evaluation; [`terminal_user`] is a person at the terminal.
//! - [`eval`] runs Table III trials through the real processes, [`hil`] the
//!   hardware-in-the-loop check, [`arm_cli`] the operator's commands to a running controller;
//!   [`latency_profile`] is what `igrasp profile` measures, [`model_report`] and
//!   [`perception_eval`] what `igrasp model` and `igrasp perception-eval` print.

pub mod arguments;
pub mod arm_backend;
pub mod arm_cli;
pub mod cli_error;
pub mod cmd;
pub mod episode_play;
pub mod eval;
pub mod hil;
pub mod interrupt;
pub mod latency_plot;
pub mod latency_profile;
pub mod model_report;
pub mod perception_eval;
pub mod process_profile;
pub mod run_config;
pub mod supervisor;
pub mod terminal_user;
pub mod watch;

pub use cli_error::{CliError, Outcome};
pub use process_profile::{ProcessSpec, Profile};
pub use supervisor::{LaunchError, ProcessExit, RunReport, SupervisorConfig};
