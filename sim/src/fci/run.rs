//! The fake robot as a process: the robot's 1 kHz clock, the two services served between
//! cycles, and the world published over iceoryx2 as the shared-memory fake arm publishes it
//! (arm states, the torques received and the object poses: what the camera and the tests
//! watch). SIGUSR1 presses the user stop, and the next one releases it.
//!
//! As a Panda does, the robot adds to the client's torques the gravity of the load it was told
//! of (`set_load`); the world's own arm and hand weigh nothing (the robot compensates them),
//! while an object in the hand keeps its weight: told of it, the robot carries it.

use super::gripper_service::GripperService;
use super::robot_service::{RobotService, ServiceCounters};
use super::settings::RobotSettings;
use super::wire_state::{STATE_BYTES, encode_state};
use crate::arm_run::{ArmRun, POSES_EVERY, SIGNAL_EVERY, await_answer, log_reflex, publish_poses};
use crate::fake_arm::{ArmMode, FakeArm};
use core::convert::Infallible;
use core::time::Duration;
use igrasp_config::ArmClock;
use node::ipc::Publisher;
use node::pacer::{Pacer, set_timer_slack_ns};
use node::process::{Process, ProcessError};
use robot_model::{ArmDynamics, DOF, ModelError, PANDA};
use shm_types::{ArmState, GripperCommand, ObjectPoses, TorqueCommand, monotonic_now_ns};
use zerocopy::IntoBytes;

/// How many states in a row `--corrupt-state-at` corrupts: a client that a loaded machine makes
/// late reads only the newest of the states waiting for it (as libfranka does), so one state
/// alone could pass unseen.
pub const CORRUPT_RUN: u64 = 5;

/// Disorder put into the state stream, to test how a client copes (0 or None: none).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StateFaults {
    /// Every this many cycles a state is sent twice.
    pub duplicate_every: u64,
    /// Every this many cycles a state is held back and sent after the next one.
    pub reorder_every: u64,
    /// The states of this cycle and the [`CORRUPT_RUN`] - 1 after it go out with a non-finite
    /// joint velocity (0: none).
    pub corrupt_at: u64,
    /// The end-effector mass the states report, kg (None: the Franka Hand's).
    pub end_effector_kg: Option<f64>,
    /// Every load set after the set-up's is reported 0.1 kg heavier than it was set.
    pub misreport_loads: bool,
}

/// Byte offset of `dq[0]` in a v5 `RobotState`.
const DQ_OFFSET: usize = 1296;

/// What a run measured.
pub struct FciRobotRun {
    /// The arm's clock and latencies, as the shared-memory arm measures them.
    pub arm: ArmRun,
    /// What the command service counted.
    pub service: ServiceCounters,
    /// What the client set.
    pub settings: RobotSettings,
    /// The disorder put into the state stream.
    pub disorder: StateDisorder,
    /// Every load mass the client set, in order, kg.
    pub loads_kg: Vec<f64>,
}

impl FciRobotRun {
    /// The run's report as one JSON object: the shared-memory arm's, plus the service's.
    pub fn report(&self, arm: &FakeArm) -> serde_json::Value {
        let mut report = self.arm.report(arm);
        let s = &self.service;
        report["fci"] = serde_json::json!({
            "connects": s.connects,
            "refused_versions": s.refused_versions,
            "refused_messages": s.refused_messages,
            "motions": s.motions,
            "reflex_aborts": s.reflex_aborts,
            "reflex_torque_nm": self.settings.reflex_torque_nm,
            "reflex_wrench": self.settings.reflex_wrench,
            "joint_stiffness_nm_per_rad": self.settings.joint_stiffness_nm_per_rad,
            "load_mass_kg": self.settings.load_mass_kg,
            "loads_kg": self.loads_kg,
            "states_sent_twice": self.disorder.sent_twice,
            "states_held_back": self.disorder.held_back,
        });
        report
    }
}

fn other(e: impl std::fmt::Display) -> ProcessError {
    ProcessError::Other(e.to_string())
}

/// Runs `arm` behind `robot` and `gripper` until SIGINT/SIGTERM.
pub fn run(
    p: &Process,
    mut arm: FakeArm,
    clock: ArmClock,
    mut robot: RobotService,
    mut gripper: GripperService,
    faults: StateFaults,
) -> Result<(FakeArm, FciRobotRun), ProcessError> {
    let states: Publisher<ArmState> = p.ipc.publisher()?;
    let torques: Publisher<TorqueCommand> = p.ipc.publisher()?;
    let poses_out: Publisher<ObjectPoses> = p.ipc.publisher()?;
    let model = ArmDynamics::new(PANDA.chain().map_err(|e: ModelError| other(e))?);
    set_timer_slack_ns(1_000);
    let mut run = ArmRun::new("state->command at the robot", clock);
    let mut pacer = Pacer::new(PANDA.interface.control_period_ns);
    let mut poses = Vec::new();
    let mut hand_commands: Vec<GripperCommand> = Vec::with_capacity(4);
    let mut disorder = StateDisorder::default();
    let mut state = arm.state();
    let mut flags = 0;
    let user_stop = std::sync::Arc::new(core::sync::atomic::AtomicBool::new(false));
    signal_hook::flag::register(
        signal_hook::consts::SIGUSR1,
        std::sync::Arc::clone(&user_stop),
    )
    .map_err(other)?;
    p.ready();
    for cycle in 0u64.. {
        if cycle.is_multiple_of(POSES_EVERY) {
            publish_poses(&poses_out, &arm, &mut poses, state.seq)?;
        }
        if user_stop.swap(false, core::sync::atomic::Ordering::Relaxed) {
            let press = !robot.user_stopped();
            if robot.set_user_stop(press) {
                arm.release();
            }
        }
        let actions = robot.serve();
        if actions.recover {
            arm.recover();
        }
        if actions.release {
            arm.release();
        }
        // Not a motion stopped in the same cycle it started: nothing would command it.
        if actions.start && robot.torque_control() {
            arm.start_motion();
        }
        if actions.recover || actions.release {
            // The state about to go out shows the recovery already.
            state = arm.state();
        }
        gripper.serve(arm.hand(), &mut hand_commands);
        for g in hand_commands.drain(..) {
            arm.command_gripper(&g);
        }
        state.published_ns = monotonic_now_ns();
        states.send(state)?;
        let frames = model.chain().forward(&state.q);
        let settings = robot.settings();
        let mut wire = encode_state(
            &state,
            robot.modes(),
            robot.reflex_flags(),
            &settings,
            &model,
            &frames,
        );
        if let Some(m) = faults.end_effector_kg {
            wire.m_ee = zerocopy::little_endian::F64::new(m);
        }
        if faults.misreport_loads && robot.loads_kg().len() > 1 {
            wire.m_load = zerocopy::little_endian::F64::new(settings.load_mass_kg + 0.1);
        }
        let bytes: &[u8; STATE_BYTES] = wire.as_bytes().try_into().map_err(other)?;
        send_with_faults(&mut robot, bytes, cycle, faults, &mut disorder);
        run.published(state.seq, state.published_ns);
        gripper.send_state(cycle, state.gripper_width_m, state.grasped == 1);
        // A state held back has not reached the client: nothing can answer it yet.
        let commanded =
            robot.awaits_commands() && arm.mode() != ArmMode::Braked && disorder.held.is_none();
        let answer = await_answer(
            || Ok::<_, Infallible>(robot.receive()),
            |c| c.message_id.saturating_sub(1),
            state.seq,
            commanded,
            &mut pacer,
            &mut run,
        );
        let Ok(answer) = answer;
        let command = answer
            .filter(|_| robot.torque_control())
            .map(|c| TorqueCommand {
                state_seq: c.message_id.saturating_sub(1),
                published_ns: 0,
                tau: c.tau_j_d,
            });
        if let Some(c) = &command {
            torques.send(*c)?;
        }
        arm.carry(load_gravity(&model, &robot.settings(), &state.q));
        state = arm.step(command.as_ref());
        if answer.is_some_and(|c| c.motion_finished) && robot.torque_control() {
            robot.finish_motion();
            arm.release();
        }
        if state.error_flags != flags {
            flags = state.error_flags;
            if flags != 0 {
                robot.on_reflex(flags);
                log_reflex(&arm, flags);
            }
        }
        if cycle.is_multiple_of(SIGNAL_EVERY) && !p.ipc.wait(Duration::ZERO) {
            break;
        }
    }
    run.overruns = pacer.overruns();
    tracing::info!(cycles = state.seq, overruns = run.overruns, "stopped");
    let run = FciRobotRun {
        arm: run,
        service: robot.counters(),
        settings: robot.settings(),
        disorder,
        loads_kg: robot.loads_kg().to_vec(),
    };
    Ok((arm, run))
}

/// The torques (Nm) with which the robot holds the load it was told of, at `q` (rad).
fn load_gravity(model: &ArmDynamics, settings: &RobotSettings, q: &[f64; DOF]) -> [f64; DOF] {
    PANDA
        .hand
        .flange_load(settings.load_mass_kg, settings.load_com_in_flange_m)
        .map_or([0.0; DOF], |load| model.payload_gravity(q, &load))
}

/// The state held back for a cycle, and what [`send_with_faults`] did.
#[derive(Debug, Clone, Default)]
pub struct StateDisorder {
    held: Option<[u8; STATE_BYTES]>,
    /// States sent a second time.
    pub sent_twice: u64,
    /// States sent after their successor.
    pub held_back: u64,
}

/// Sends `state`, duplicated or held back for one cycle as `faults` asks.
fn send_with_faults(
    robot: &mut RobotService,
    state: &[u8; STATE_BYTES],
    cycle: u64,
    faults: StateFaults,
    disorder: &mut StateDisorder,
) {
    let every = |n: u64| n > 0 && cycle > 0 && cycle.is_multiple_of(n);
    if faults.corrupt_at > 0
        && (faults.corrupt_at..faults.corrupt_at + CORRUPT_RUN).contains(&cycle)
    {
        let mut corrupt = *state;
        corrupt[DQ_OFFSET..DQ_OFFSET + 8].copy_from_slice(&f64::NAN.to_le_bytes());
        tracing::warn!(cycle, "a state sent with a NaN joint velocity");
        return robot.send_state(&corrupt);
    }
    if every(faults.reorder_every) && disorder.held.is_none() {
        disorder.held = Some(*state);
        return;
    }
    robot.send_state(state);
    if let Some(older) = disorder.held.take() {
        robot.send_state(&older);
        disorder.held_back += 1;
    }
    if every(faults.duplicate_every) {
        robot.send_state(state);
        disorder.sent_twice += 1;
    }
}
