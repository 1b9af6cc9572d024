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
    /// Stop: decelerate to rest and cancel every queued motion.
    Stop,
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
        ArmCommand::Recover => (ArmAction::Recover, true, 0.3),
    };
    if !(speed > 0.0 && speed <= 1.0) {
        eprintln!("[igrasp] --speed {speed} is outside (0, 1]");
        return ExitCode::from(2);
    }
    let result = shm_types::ipc::Ipc::open("igrasp_arm", &config.ipc)
        .map_err(igrasp::arm_cli::ArmCliError::from)
        .and_then(|ipc| run(&ipc, action, wait, speed, &config.robot.home_q_rad));
    match result {
        Ok(report) => print_report(&report.json, report.ok),
        Err(e) => {
            eprintln!("[igrasp] {e}");
            ExitCode::FAILURE
        }
    }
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
        } => {
            if let Err(e) = igrasp_config::Config::load_for_process(config.as_deref()) {
                eprintln!("[igrasp] {e}");
                return ExitCode::from(2);
            }
            let stop = Arc::new(AtomicBool::new(false));
            for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
                if let Err(e) = signal_hook::flag::register(signal, Arc::clone(&stop)) {
                    eprintln!("[igrasp] cannot handle signal {signal}: {e}");
                    return ExitCode::FAILURE;
                }
            }
            let Some(bin_dir) = bin_dir.or_else(supervisor::own_bin_dir) else {
                eprintln!("[igrasp] cannot locate the process binaries; pass --bin-dir");
                return ExitCode::FAILURE;
            };
            let supervision = SupervisorConfig {
                duration: duration.map(Duration::from_secs_f64),
                ..SupervisorConfig::new(bin_dir, config)
            };
            match supervisor::run(profile.processes(), &supervision, &stop) {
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
            let Some(bin_dir) = args.bin_dir.clone().or_else(supervisor::own_bin_dir) else {
                eprintln!("[igrasp] cannot locate the process binaries; pass --bin-dir");
                return ExitCode::FAILURE;
            };
            let options = match args.options(bin_dir) {
                Ok(o) => o,
                Err(e) => {
                    eprintln!("[igrasp] {e}");
                    return ExitCode::from(2);
                }
            };
            match igrasp::hil::run(&options) {
                Ok(report) => {
                    if let Some(file) = &args.plot
                        && let Err(e) = igrasp::latency_plot::write_svg(file, &report.json)
                    {
                        eprintln!("[igrasp] {}: {e}", file.display());
                        return ExitCode::FAILURE;
                    }
                    print_report(&report.json, report.ok)
                }
                Err(e) => {
                    eprintln!("[igrasp] {e}");
                    ExitCode::FAILURE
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
