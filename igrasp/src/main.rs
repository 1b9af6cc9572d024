//! `igrasp`: starts and supervises the processes of a profile.

use clap::{Parser, Subcommand};
use igrasp::{Profile, SupervisorConfig, supervisor};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

/// Interactive, language-guided grasping with attribute-guided disambiguation.
#[derive(Parser)]
#[command(version)]
struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Start the processes of a profile and supervise them until Ctrl-C.
    Run {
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
        #[arg(long, value_enum, default_value_t = igrasp::arm_backend::ArmBackend::Shm)]
        backend: igrasp::arm_backend::ArmBackend,
    },
    /// Kinematics and dynamics of an arm URDF at one configuration.
    Model {
        /// The URDF (default: the project's config/panda.urdf).
        #[arg(long, value_name = "FILE")]
        urdf: Option<PathBuf>,
        /// Joint angles q1,...,q7, rad.
        #[arg(long, allow_hyphen_values = true)]
        q: String,
        /// The link whose frame is the TCP.
        #[arg(long, default_value = controller::model::DEFAULT_TCP_LINK)]
        tcp_link: String,
        /// Print one JSON object on the last line (the only output format).
        #[arg(long)]
        json: bool,
    },
    /// Check and move the arm through a running controller (same config and IGRASP_IPC_PREFIX).
    Arm {
        /// What to do.
        #[command(subcommand)]
        action: ArmCommand,
        /// TOML file overriding any subset of the defaults.
        #[arg(long, value_name = "FILE", global = true)]
        config: Option<PathBuf>,
        /// Print one JSON object on the last line (the only output format).
        #[arg(long, global = true)]
        json: bool,
    },
    /// Hardware in the loop: start the controller and the fake arm, point at random free spots
    /// of the table, grasp seeded objects, and report the arm's and the controller's figures.
    /// Exit 0 only when the run completed without a reflex.
    Hil(igrasp::hil::HilArgs),
    /// The paper's Table III on the fake robot: seeded configurations (8-10 objects, a target,
    /// an ambiguous query) each run through the whole system with the simulated user; success
    /// is the target lifted in the gripper. Progress on stderr, one JSON object last.
    Eval(igrasp::eval::EvalArgs),
    /// Latency profile of the whole system over N episodes on the real-time clock: every
    /// sample's trail (frame -> grounding -> decision -> motion start -> done, question ->
    /// answer, the 1 kHz loop's jitter), p50 / p99 / max per stage, the raw trail as CSV.
    Profile(igrasp::eval::ProfileArgs),
    /// Print the effective configuration as TOML.
    Config {
        /// TOML file overriding any subset of the defaults.
        #[arg(long, value_name = "FILE")]
        config: Option<PathBuf>,
    },
    /// Render seeded scenes with queries, run the perception pipeline on their colour and depth
    /// alone, and score it against the ground truth (objectness, colour, grounding, latency).
    PerceptionEval {
        /// Scenes to render.
        #[arg(long, default_value_t = 50)]
        scenes: u64,
        /// Seed of the first scene.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// TOML file overriding any subset of the defaults (models, objectness parameters).
        #[arg(long, value_name = "FILE")]
        config: Option<PathBuf>,
        /// Print one JSON object on the last line (the only output format).
        #[arg(long)]
        json: bool,
    },
}

/// Who answers the robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum User {
    /// `sim user`: knows its target from the world's truth.
    Sim,
    /// A person typing at the launcher's terminal.
    Terminal,
}

#[derive(Subcommand)]
enum ArmCommand {
    /// The controller's state: mode, fault, q, TCP, gripper.
    Status,
    /// Point at a base-frame position (the TCP 0.15 m above it, pointing down).
    Point {
        /// Position x,y,z in the base frame, m.
        #[arg(long, allow_hyphen_values = true)]
        at: String,
        /// Return once the request is sent.
        #[arg(long)]
        no_wait: bool,
        /// Fraction of the robot's speed limits (capped by the controller's configuration).
        #[arg(long, default_value_t = 0.3)]
        speed: f64,
    },
    /// Go to the home pose.
    Home {
        /// Return once the request is sent.
        #[arg(long)]
        no_wait: bool,
        /// Fraction of the robot's speed limits (capped by the controller's configuration).
        #[arg(long, default_value_t = 0.3)]
        speed: f64,
    },
    /// Stop: decelerate to rest, cancel every queued motion, and refuse motions until a resume.
    Stop,
    /// Leave a stop: motions are accepted again (the arm does not move).
    Resume,
    /// Leave a latched fault (clears the arm's reflex, then holds where the arm is).
    Recover,
}

fn arm(action: ArmCommand, config: Option<PathBuf>) -> ExitCode {
    use igrasp::arm_cli::{ArmAction, parse_point, run};
    let config = match igrasp_config::Config::load_for_process(config.as_deref()) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("[igrasp] {e}");
            return ExitCode::from(2);
        }
    };
    let (action, wait, speed) = match action {
        ArmCommand::Status => (ArmAction::Status, true, 0.3),
        ArmCommand::Point { at, no_wait, speed } => match parse_point(&at) {
            Ok(at) => (ArmAction::Point { at }, !no_wait, speed),
            Err(e) => {
                eprintln!("[igrasp] {e}");
                return ExitCode::from(2);
            }
        },
        ArmCommand::Home { no_wait, speed } => (ArmAction::Home, !no_wait, speed),
        ArmCommand::Stop => (ArmAction::Stop, true, 0.3),
        ArmCommand::Resume => (ArmAction::Resume, true, 0.3),
        ArmCommand::Recover => (ArmAction::Recover, true, 0.3),
    };
    if !(speed > 0.0 && speed <= 1.0) {
        eprintln!("[igrasp] --speed {speed} is outside (0, 1]");
        return ExitCode::from(2);
    }
    let result = shm_types::ipc::Ipc::open("igrasp_arm", &config.ipc)
        .map_err(igrasp::arm_cli::ArmCliError::from)
        .and_then(|ipc| run(&ipc, action, wait, speed, &config));
    match result {
        Ok(report) => print_report(&report.json, report.ok),
        Err(e) => {
            eprintln!("[igrasp] {e}");
            ExitCode::FAILURE
        }
    }
}

/// Where the process binaries are: `--bin-dir`, else beside the launcher (said when neither).
fn binaries(bin_dir: Option<PathBuf>) -> Option<PathBuf> {
    let found = bin_dir.or_else(supervisor::own_bin_dir);
    if found.is_none() {
        eprintln!("[igrasp] cannot locate the process binaries; pass --bin-dir");
    }
    found
}

/// Prints the JSON line; exit 0 when `ok`.
fn print_report(json: &serde_json::Value, ok: bool) -> ExitCode {
    println!("{json}");
    if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}

fn eval(args: &igrasp::eval::EvalArgs) -> ExitCode {
    if let Some(file) = &args.write_configurations {
        let written = igrasp::eval::configurations(args).and_then(|c| {
            igrasp::eval_configurations::EvalConfigurations {
                seed: args.seed,
                configuration: c,
            }
            .save(file)
            .map_err(Into::into)
        });
        return match written {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("[igrasp] {e}");
                ExitCode::from(2)
            }
        };
    }
    let Some(bin_dir) = binaries(args.bin_dir.clone()) else {
        return ExitCode::FAILURE;
    };
    let Some(interrupt) = interrupt() else {
        return ExitCode::FAILURE;
    };
    match igrasp::eval::run(args, bin_dir, &interrupt) {
        Ok((json, table)) => {
            if let Some(t) = table {
                print!("{t}");
            }
            println!("{json}");
            interrupted_or(&interrupt, ExitCode::SUCCESS)
        }
        Err(e) => {
            eprintln!("[igrasp] {e}");
            interrupted_or(&interrupt, ExitCode::from(2))
        }
    }
}

/// SIGINT and SIGTERM handled from now on (a long run stops between its steps), or None,
/// said, when they cannot be.
fn interrupt() -> Option<igrasp::interrupt::Interrupt> {
    igrasp::interrupt::Interrupt::register()
        .map_err(|e| eprintln!("[igrasp] cannot handle SIGINT and SIGTERM: {e}"))
        .ok()
}

/// 130 or 143 when a signal stopped the run, else `code`.
fn interrupted_or(interrupt: &igrasp::interrupt::Interrupt, code: ExitCode) -> ExitCode {
    interrupt.exit_code().map_or(code, ExitCode::from)
}

fn main() -> ExitCode {
    match Args::parse().command {
        Command::Arm {
            action,
            config,
            json: _,
        } => arm(action, config),
        Command::Run {
            profile,
            config,
            duration,
            bin_dir,
            user,
            speak,
            pictures,
            backend,
        } => {
            let loaded = match igrasp_config::Config::load_for_process(config.as_deref()) {
                Ok(c) => c,
                Err(e) => {
                    eprintln!("[igrasp] {e}");
                    return ExitCode::from(2);
                }
            };
            if user == User::Terminal && profile != Profile::Demo {
                eprintln!("[igrasp] --user terminal needs the demo profile");
                return ExitCode::from(2);
            }
            if speak && !igrasp::terminal_user::espeak_available() {
                eprintln!(
                    "[igrasp] --speak: espeak-ng is not installed; the questions are printed only"
                );
            }
            let stop = Arc::new(AtomicBool::new(false));
            for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
                if let Err(e) = signal_hook::flag::register(signal, Arc::clone(&stop)) {
                    eprintln!("[igrasp] cannot handle signal {signal}: {e}");
                    return ExitCode::FAILURE;
                }
            }
            let Some(bin_dir) = binaries(bin_dir) else {
                return ExitCode::FAILURE;
            };
            let backend_args = match backend.args() {
                Ok(a) => a,
                Err(e) => {
                    eprintln!(
                        "[igrasp] --backend {}: no free loopback port: {e}",
                        backend.name()
                    );
                    return ExitCode::FAILURE;
                }
            };
            let supervision = SupervisorConfig {
                duration: duration.map(Duration::from_secs_f64),
                extra_args: vec![
                    ("arm", backend_args.arm),
                    ("controller", backend_args.controller),
                ],
                ..SupervisorConfig::new(bin_dir, config)
            };
            let ready = std::sync::Arc::clone(&supervision.all_ready);
            let processes: Vec<_> = profile
                .processes_on(backend)
                .iter()
                .copied()
                .filter(|p| user == User::Sim || p.name != "user")
                .collect();
            let outcome = std::thread::scope(|scope| {
                let run = scope.spawn(|| supervisor::run(&processes, &supervision, &stop));
                let watcher = (profile == Profile::Demo).then(|| {
                    let dir = pictures.clone().unwrap_or_else(|| {
                        let now = std::time::SystemTime::now()
                            .duration_since(std::time::UNIX_EPOCH)
                            .map_or(0, |d| d.as_secs());
                        PathBuf::from(format!("demo_runs/{now}"))
                    });
                    let (loaded, stop) = (&loaded, &stop);
                    scope.spawn(move || {
                        let verdict = shm_types::ipc::Ipc::open("igrasp_watch", &loaded.ipc)
                            .map_err(|e| e.to_string())
                            .and_then(|ipc| {
                                let person = user == User::Terminal;
                                igrasp::run_watch::watch_demo(&ipc, loaded, stop, &dir, person)
                            });
                        match verdict {
                            Ok(v) => {
                                eprintln!("[igrasp] pictures in {}", dir.display());
                                eprintln!("[igrasp] {v}");
                            }
                            Err(e) => eprintln!("[igrasp] watching the demo: {e}"),
                        }
                    })
                });
                if user == User::Terminal {
                    let talked = shm_types::ipc::Ipc::open("igrasp_terminal", &loaded.ipc)
                        .map_err(|e| e.to_string())
                        .and_then(|ipc| {
                            igrasp::terminal_user::run(&ipc, &stop, &ready, speak)
                                .map_err(|e| e.to_string())
                        });
                    if let Err(e) = talked {
                        eprintln!("[igrasp] terminal user: {e}");
                    }
                    stop.store(true, std::sync::atomic::Ordering::Relaxed);
                }
                let report = supervisor::joined(run);
                // The run is over: the watcher writes what it saw.
                stop.store(true, std::sync::atomic::Ordering::Relaxed);
                if let Some(w) = watcher {
                    let _ = w.join();
                }
                report
            });
            match outcome {
                Ok(report) => {
                    for exit in &report.exits {
                        eprintln!("[igrasp] {}: {}", exit.name, exit.status);
                    }
                    match &report.failure {
                        Some(f) => {
                            eprintln!(
                                "[igrasp] failed: process {} ended the run with {}",
                                f.name, f.status
                            );
                            ExitCode::FAILURE
                        }
                        None if report.success() => ExitCode::SUCCESS,
                        None => ExitCode::FAILURE,
                    }
                }
                Err(e) => {
                    eprintln!("[igrasp] {e}");
                    ExitCode::FAILURE
                }
            }
        }
        Command::Model {
            urdf,
            q,
            tcp_link,
            json: _,
        } => {
            let report = igrasp::model_report::parse_q(&q)
                .and_then(|q| igrasp::model_report::model_report(urdf.as_deref(), &tcp_link, &q));
            match report {
                Ok(v) => {
                    println!("{v}");
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("[igrasp] {e}");
                    ExitCode::from(2)
                }
            }
        }
        Command::PerceptionEval {
            scenes,
            seed,
            config,
            json: _,
        } => {
            let outcome = igrasp_config::Config::load_for_process(config.as_deref())
                .map_err(|e| e.to_string())
                .and_then(|c| {
                    igrasp::perception_eval::evaluate(&c, scenes, seed).map_err(|e| e.to_string())
                });
            match outcome {
                Ok(scores) => {
                    println!("{}", scores.to_json());
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("[igrasp] {e}");
                    ExitCode::from(2)
                }
            }
        }
        Command::Hil(args) => {
            let Some(bin_dir) = binaries(args.bin_dir.clone()) else {
                return ExitCode::FAILURE;
            };
            let options = match args.options(bin_dir) {
                Ok(o) => o,
                Err(e) => {
                    eprintln!("[igrasp] {e}");
                    return ExitCode::from(2);
                }
            };
            let Some(interrupt) = interrupt() else {
                return ExitCode::FAILURE;
            };
            match igrasp::hil::run(&options, &interrupt) {
                Ok(report) => {
                    if let Some(file) = &args.plot
                        && let Err(e) = igrasp::latency_plot::write_svg(file, &report.json)
                    {
                        eprintln!("[igrasp] {}: {e}", file.display());
                        return ExitCode::FAILURE;
                    }
                    let code = print_report(&report.json, report.ok);
                    interrupted_or(&interrupt, code)
                }
                Err(e) => {
                    eprintln!("[igrasp] {e}");
                    interrupted_or(&interrupt, ExitCode::FAILURE)
                }
            }
        }
        Command::Eval(args) => eval(&args),
        Command::Profile(args) => {
            let Some(bin_dir) = binaries(args.bin_dir.clone()) else {
                return ExitCode::FAILURE;
            };
            let Some(interrupt) = interrupt() else {
                return ExitCode::FAILURE;
            };
            match igrasp::eval::profile(&args, bin_dir, &interrupt) {
                Ok((table, json)) => {
                    print!("{table}");
                    println!("{json}");
                    interrupted_or(&interrupt, ExitCode::SUCCESS)
                }
                Err(e) => {
                    eprintln!("[igrasp] {e}");
                    interrupted_or(&interrupt, ExitCode::from(2))
                }
            }
        }
        Command::Config { config } => {
            match igrasp_config::Config::load_for_process(config.as_deref()) {
                Ok(c) => {
                    print!("{}", c.to_toml());
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("[igrasp] {e}");
                    ExitCode::from(2)
                }
            }
        }
    }
}
