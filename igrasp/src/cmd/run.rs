//! `igrasp run`: starts the processes of a profile and supervises them ([`crate::supervisor`]);
//! in the demo it watches the run from outside for its verdict and pictures ([`crate::watch`]),
//! and with `--user terminal` a person at this terminal is the user ([`crate::terminal_user`]).

use crate::arm_backend::ArmBackend;
use crate::cli_error::{CliError, Outcome};
use crate::process_profile::Profile;
use crate::supervisor::{self, RunReport, SupervisorConfig};
use igrasp_config::Config;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// The arguments of `igrasp run`.
#[derive(clap::Args)]
pub struct RunArgs {
    /// Which processes to start.
    #[arg(long, value_enum, default_value = "demo")]
    profile: Profile,
    /// TOML file overriding any subset of config/igrasp.toml, handed to every process.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Stop after this many seconds.
    #[arg(long, value_name = "SECONDS")]
    duration: Option<f64>,
    /// Directory of the process binaries (default: the launcher's own).
    #[arg(long, value_name = "DIR")]
    bin_dir: Option<PathBuf>,
    /// Who answers the robot: the simulated user, or a person typing at this terminal
    /// (demo profile; the run ends when the dialogue does).
    #[arg(long, value_enum, default_value = "sim")]
    user: User,
    /// Say the robot's words aloud through espeak-ng too (with --user terminal).
    #[arg(long)]
    speak: bool,
    /// Folder for the demo's pictures (camera with boxes, belief bars, joints, verdict);
    /// default demo_runs/<unix time>/, named at the end of the run.
    #[arg(long, value_name = "DIR")]
    pictures: Option<PathBuf>,
    /// The controller's backend: the fake arm over iceoryx2, or the same world behind the
    /// Franka Control Interface on loopback.
    #[arg(long, value_enum, default_value_t = ArmBackend::Shm)]
    backend: ArmBackend,
}

/// Who answers the robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum User {
    /// `sim user`: knows its target from the world's truth.
    Sim,
    /// A person typing at the launcher's terminal.
    Terminal,
}

/// Runs the profile until its duration, Ctrl-C, the end of a person's dialogue, or a process's
/// death (which is an error naming it).
pub fn run(args: RunArgs) -> Result<Outcome, CliError> {
    let config = Config::load_for_process(args.config.as_deref())?;
    if args.user == User::Terminal && args.profile != Profile::Demo {
        return Err(CliError::Conflict("--user terminal needs the demo profile"));
    }
    if args.speak && !crate::terminal_user::espeak_available() {
        eprintln!("[igrasp] --speak: espeak-ng is not installed; the questions are printed only");
    }
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, Arc::clone(&stop)).map_err(CliError::Signals)?;
    }
    let bin_dir = super::binaries(args.bin_dir.clone())?;
    let backend_args = args
        .backend
        .args()
        .map_err(|source| CliError::NoLoopbackPort {
            backend: args.backend.name(),
            source,
        })?;
    let person = args.user == User::Terminal;
    let dir = args.pictures.clone().unwrap_or_else(default_pictures_dir);
    // A person reads the dialogue: the processes' logs go to files, named before it starts.
    let log_dir = person.then(|| dir.join("logs"));
    if let Some(logs) = &log_dir {
        fresh_log_dir(logs, args.profile.processes_on(args.backend))?;
        eprintln!("[igrasp] the processes' logs go to {}/", logs.display());
    }
    let supervision = SupervisorConfig {
        duration: args.duration.map(Duration::from_secs_f64),
        extra_args: vec![
            ("arm", backend_args.arm),
            ("controller", backend_args.controller),
        ],
        log_dir,
        ..SupervisorConfig::new(bin_dir, args.config.clone())
    };
    let processes: Vec<_> = args
        .profile
        .processes_on(args.backend)
        .iter()
        .copied()
        .filter(|p| args.user == User::Sim || p.name != "user")
        .collect();
    let report = std::thread::scope(|scope| {
        let run = scope.spawn(|| supervisor::run(&processes, &supervision, &stop));
        let watcher = (args.profile == Profile::Demo).then(|| {
            let (config, stop, dir) = (&config, &stop, &dir);
            scope.spawn(move || watch(config, stop, dir, person))
        });
        if person {
            talk(&config, &stop, &supervision.all_ready, args.speak);
            stop.store(true, Ordering::Relaxed);
        }
        let report = supervisor::joined(run);
        // The run is over: the watcher writes what it saw.
        stop.store(true, Ordering::Relaxed);
        if let Some(w) = watcher {
            let _ = w.join();
        }
        report
    })?;
    judge(&report, person)
}

/// Makes `dir` hold an empty, writable log file for the launcher and each of `processes` (the
/// supervisor appends to them; a file it could not open would put that log on the screen).
fn fresh_log_dir(
    dir: &Path,
    processes: &[crate::process_profile::ProcessSpec],
) -> Result<(), CliError> {
    let failed = |path: PathBuf| move |source| CliError::Write { path, source };
    std::fs::create_dir_all(dir).map_err(failed(dir.to_path_buf()))?;
    for name in processes.iter().map(|p| p.name).chain(["igrasp"]) {
        let file = dir.join(format!("{name}.log"));
        std::fs::File::create(&file).map_err(failed(file))?;
    }
    Ok(())
}

/// demo_runs/<unix time>/.
fn default_pictures_dir() -> PathBuf {
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    PathBuf::from(format!("demo_runs/{now}"))
}

/// Watches the demo to its end and says the verdict and where the pictures are.
fn watch(config: &Config, stop: &AtomicBool, dir: &Path, person: bool) {
    let verdict = node::ipc::Ipc::open("igrasp_watch", &config.ipc)
        .map_err(crate::watch::WatchError::from)
        .and_then(|ipc| crate::watch::watch_demo(&ipc, config, stop, dir, person));
    match verdict {
        Ok(v) => {
            eprintln!("[igrasp] pictures in {}", dir.display());
            eprintln!("[igrasp] {v}");
        }
        Err(e) => eprintln!("[igrasp] watching the demo: {e}"),
    }
}

/// The person at this terminal talks with the robot until the dialogue ends or `stop` is set.
fn talk(config: &Config, stop: &AtomicBool, ready: &AtomicBool, speak: bool) {
    let talked = node::ipc::Ipc::open("igrasp_terminal", &config.ipc)
        .and_then(|ipc| crate::terminal_user::run(&ipc, config, stop, ready, speak));
    if let Err(e) = talked {
        eprintln!("[igrasp] terminal user: {e}");
    }
}

/// Says how every process ended (to a person, only those that did not end cleanly); an error
/// when one of them ended the run.
fn judge(report: &RunReport, person: bool) -> Result<Outcome, CliError> {
    for exit in report.exits.iter().filter(|e| !person || !e.clean) {
        eprintln!("[igrasp] {}: {}", exit.name, exit.status);
    }
    match &report.failure {
        Some(f) => Err(CliError::ProcessFailed {
            name: f.name,
            status: f.status.clone(),
        }),
        None => Ok(Outcome::of(report.success())),
    }
}
