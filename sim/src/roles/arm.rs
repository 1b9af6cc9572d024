//! `sim arm`: the fake Panda over iceoryx2, on the robot's 1 kHz clock ([`crate::arm_run`]).

use super::other;
use crate::{CommandDrops, FakeArm, Scene, TcpPush};
use igrasp_config::ArmClock;
use node::process::{CommonArgs, Process, ProcessError, ReportArg};
use std::path::PathBuf;

/// How the fake arm runs.
#[derive(clap::Args)]
pub struct ArmArgs {
    /// The arm's URDF for the physics engine (default: the project's config/panda.urdf).
    #[arg(long, value_name = "FILE")]
    urdf: Option<PathBuf>,
    /// Step as soon as the controller has answered (waiting at most 250 ms under torque
    /// control, 1 ms otherwise), whatever
    /// `sim.arm_clock` says: evaluation runs faster than real time.
    #[arg(long)]
    lockstep: bool,
    /// Run on this CPU only (keep it off a real-time controller's core: on the robot the arm
    /// is not on the PC at all).
    #[arg(long, value_name = "N")]
    cpu: Option<usize>,
    /// Run under SCHED_FIFO at this priority (1..99), as a real robot's clock is never late
    /// for the PC's scheduler.
    #[arg(long, value_name = "P", value_parser = clap::value_parser!(u32).range(1..100))]
    realtime_priority: Option<u32>,
    /// Discard this many commands in a row, as if they came late (the last torques stay
    /// applied), once every `--drop-every` cycles: a starved controller on any machine.
    #[arg(long, value_name = "N", default_value_t = 0, requires = "drop_every")]
    drop_commands: u64,
    /// Cycles from one run of discarded commands to the next (at least `--drop-commands`).
    #[arg(long, value_name = "CYCLES", default_value_t = 0)]
    drop_every: u64,
    /// Push the TCP with a force (base frame, N) for CYCLES cycles from CYCLE cycles after the
    /// first command, as a person's hand would: CYCLE:CYCLES:FX,FY,FZ. May be given more than
    /// once.
    #[arg(long, value_name = "PUSH")]
    push: Vec<String>,
    /// Where the exit report goes.
    #[command(flatten)]
    pub report: ReportArg,
}

/// Runs the fake arm in `scene` until the process is asked to stop, then writes its report.
pub fn run(common: &CommonArgs, scene: &Scene, options: &ArmArgs) -> Result<(), ProcessError> {
    let (p, arm) = start("sim_arm", common, scene, options)?;
    let (arm, run) = crate::arm_run::run(&p, arm, p.config.sim.arm_clock)?;
    tracing::info!("latency {}", run.latency);
    options.report.write(&run.report(&arm))
}

/// The process `name` and its arm, with `options`' clock, CPU and priority applied.
pub fn start(
    name: &'static str,
    common: &CommonArgs,
    scene: &Scene,
    options: &ArmArgs,
) -> Result<(Process, FakeArm), ProcessError> {
    let mut p = Process::start(name, common)?;
    if options.lockstep {
        p.config.sim.arm_clock = ArmClock::Lockstep;
    }
    let urdf = match &options.urdf {
        Some(file) => std::fs::read_to_string(file)
            .map_err(|e| ProcessError::Other(format!("{}: {e}", file.display())))?,
        None => robot_model::PANDA.urdf.to_string(),
    };
    if let Some(cpu) = options.cpu {
        node::realtime::pin_to_cpu(cpu)
            .map_err(|e| ProcessError::Other(format!("--cpu {cpu}: {e}")))?;
    }
    if let Some(p) = options.realtime_priority {
        node::realtime::set_fifo_priority(p)
            .map_err(|e| ProcessError::Other(format!("--realtime-priority {p}: {e}")))?;
    }
    let drops = CommandDrops::new(options.drop_commands, options.drop_every).map_err(other)?;
    let pushes = options
        .push
        .iter()
        .map(|t| TcpPush::parse(t))
        .collect::<Result<Vec<_>, _>>()
        .map_err(other)?;
    let arm = FakeArm::new(&p.config, &urdf, scene)
        .and_then(|a| a.with_drops(drops).with_pushes(pushes))
        .map_err(other)?;
    tracing::info!(engine = arm.engine().name(), clock = ?p.config.sim.arm_clock, "arm");
    Ok((p, arm))
}
