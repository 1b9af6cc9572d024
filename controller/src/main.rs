//! The controller process: the control thread answers every arm state (nothing but control);
//! this thread runs the non-real-time side ([`IoSide`]) until the process is told to end,
//! brings the arm to rest, and waits a bounded time for the control thread.

use clap::Parser;
use controller::ControlStateMachine;
use controller::fci::{HandShared, run_fci_control_thread};
use controller::planning::Planning;
use controller::runtime::{ArmSide, EXIT_TIMEOUT, IoSide, Queues, run_control_thread};
use core::sync::atomic::{AtomicBool, Ordering};
use core::time::Duration;
use igrasp_config::ControllerBackend;
use node::process::{CommonArgs, Process, ProcessError, ReportArg, exit_with};
use std::process::ExitCode;
use std::sync::Arc;

/// The 1 kHz Panda joint-impedance controller.
#[derive(Parser)]
#[command(version)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    #[command(flatten)]
    report: ReportArg,
    /// The arm to drive, instead of `[controller] backend`.
    #[arg(long, value_parser = ["shm", "fci"])]
    backend: Option<String>,
    /// The robot's address (host or host:port), instead of `[controller.fci] robot_address`.
    #[arg(long, value_name = "ADDRESS")]
    robot: Option<String>,
    /// The hand's address, instead of `[controller.fci] gripper_address`.
    #[arg(long, value_name = "ADDRESS")]
    gripper: Option<String>,
}

impl Args {
    /// The command line's choices over the configuration's.
    fn override_config(&self, config: &mut igrasp_config::Config) {
        let c = &mut config.controller;
        match self.backend.as_deref() {
            Some("fci") => c.backend = ControllerBackend::Fci,
            Some(_) => c.backend = ControllerBackend::Shm,
            None => {}
        }
        if let Some(a) = &self.robot {
            c.fci.robot_address.clone_from(a);
        }
        if let Some(a) = &self.gripper {
            c.fci.gripper_address.clone_from(a);
        }
    }
}

fn main() -> ExitCode {
    exit_with(run(&Args::parse()))
}

fn other(e: impl std::fmt::Display) -> ProcessError {
    ProcessError::Other(e.to_string())
}

fn run(args: &Args) -> Result<(), ProcessError> {
    let mut p = Process::start("controller", &args.common)?;
    if let Ok(us) = std::env::var(controller::runtime::PAD_COMPUTE_ENV) {
        tracing::warn!(
            "{} = {us}: every command is sent {us} us late (a test's slow controller)",
            controller::runtime::PAD_COMPUTE_ENV
        );
    }
    args.override_config(&mut p.config);
    if p.config.controller.backend == ControllerBackend::Fci {
        let pad = std::env::var(controller::runtime::PAD_COMPUTE_ENV).ok();
        controller::fci::refuse_test_settings(&p.config, pad.as_deref()).map_err(other)?;
        controller::fci::audit_realtime(&p.config).map_err(other)?;
    }
    let hand = Arc::new(HandShared::default());
    let arm = ArmSide::open(&p.config, &p.ipc, &hand)?;
    let mut side = IoSide::open(&p.ipc, arm, &p.config).map_err(other)?;
    let planning = Planning::spawn(&p.config).map_err(other)?;
    let machine = ControlStateMachine::new(&p.config).map_err(other)?;
    let mut queues = Queues::new();
    let (rt_ends, mut io) = queues.split();
    let running = AtomicBool::new(true);

    std::thread::scope(|scope| {
        let control = std::thread::Builder::new()
            .name("control".into())
            .spawn_scoped(scope, || {
                let report = match p.config.controller.backend {
                    ControllerBackend::Shm => {
                        run_control_thread(&p.config, machine, rt_ends, &running).map_err(other)
                    }
                    ControllerBackend::Fci => {
                        run_fci_control_thread(&p.config, machine, rt_ends, &running, &hand)
                            .map_err(other)
                    }
                };
                running.store(false, Ordering::Relaxed);
                report
            })
            .map_err(other)?;
        p.ready();
        let mut outcome = Ok(());
        while running.load(Ordering::Relaxed) && p.ipc.wait(Duration::from_millis(1)) {
            if let Err(e) = side.poll(&planning, &mut io) {
                outcome = Err(e.into());
                break;
            }
        }
        let leaving = std::time::Instant::now();
        // Leaving: bring a moving arm to rest first rather than abandon it to its reflexes.
        if running.load(Ordering::Relaxed) {
            side.stop_before_exit(&planning, &mut io);
        }
        running.store(false, Ordering::Relaxed);
        let cut = side.await_end(&control, io.liveness, leaving + EXIT_TIMEOUT);
        if !control.is_finished() {
            let why = match cut {
                Some(call) => {
                    format!("it waited on the robot in {call}, even once its connection was cut")
                }
                None => "it hangs".to_owned(),
            };
            tracing::error!(
                "the control thread did not end within {EXIT_TIMEOUT:?}: {why}; exiting"
            );
            node::process::flush_logs();
            std::process::exit(1);
        }
        let report = control
            .join()
            .map_err(|_| other("the control thread panicked"))??;
        if let Some(call) = cut {
            outcome = outcome.and(Err(other(format!(
                "at exit the control thread still waited on the robot in {call}: its connection was cut"
            ))));
        }
        tracing::info!(
            cycles = report.counters.cycles,
            rejected = report.rejected,
            skipped = report.skipped,
            events_dropped = report.counters.events_dropped,
            realtime = ?report.realtime,
            requests = %side.requests(),
            "stopped"
        );
        tracing::info!("latency {}", report.reaction);
        tracing::info!("latency {}", report.compute);
        args.report.write(&serde_json::json!({
            "cycles": report.counters.cycles,
            "rejected_states": report.rejected,
            "skipped_states": report.skipped,
            "events_dropped": report.counters.events_dropped,
            "realtime": format!("{:?}", report.realtime),
            "state_to_command": report.reaction.summary_json(),
            "compute": report.compute.summary_json(),
            "loads_identified": side.loads_identified(),
        }))?;
        outcome
    })
}
