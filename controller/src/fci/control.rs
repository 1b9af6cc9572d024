//! The control thread over FCI. The robot is the clock: franka-rs's torque callback hands over
//! each state, and [`CallbackStep::torques`] answers it with the very same
//! [`ControlThread::poll`] the shared-memory backend runs; requests, events and snapshots cross
//! to the other thread only through its preallocated queues. Between motions (before the first
//! one, while the robot is in a reflex or stopped by its user) states are read without
//! commanding, so the state machine sees what the robot reports, latches the fault and waits for
//! `Recover`, which becomes the robot's automatic error recovery, carried out on this thread at
//! the moment the state machine asks for it.
//!
//! Whatever ends external control without the controller asking (a reflex, a preemption, a
//! refused motion, a set-up the robot refused) is a fault of the state machine's, latched until
//! `Recover`: torque control never starts again on its own.
//!
//! Connecting, setting the robot up, recovering and logging happen here too, but only between
//! motions, never inside the 1 kHz callback.

use super::callback_link::CallbackLink;
use super::gripper::HandShared;
use super::recovery::RecoveryStep;
use super::robot_errors::RobotErrorNames;
use super::setup::{RobotLoad, connect, send_load, set_up};
use super::state_bridge::{HandReading, arm_state_of};
use crate::realtime_audit::{RealtimeAudit, set_ordinary_scheduler};
use crate::runtime::{ControlReport, ControlThread, RobotCall, RtEnds};
use crate::state_machine::{
    ControlStateMachine, MachineLimits, REST_CYCLES, REST_VELOCITY_RAD_PER_S,
};
use core::sync::atomic::{AtomicBool, Ordering};
use franka::{FrankaError, FrankaResult, MAX_CUTOFF_FREQUENCY, Robot, RobotMode, Torques};
use igrasp_config::{Config, ControllerConfig, FciConfig};
use node::realtime::{self, RealtimeError};
use robot_model::{ArmDynamics, ModelError, PANDA};
use shm_types::{error_flags, monotonic_now_ns};
use std::time::{Duration, Instant};

/// Cycles in a row the state machine may leave unanswered while it controls (each answered with
/// the robot's last torques, as a lost command is) before the arm is handed to the robot.
pub const MAX_UNCOMMANDED_CYCLES: u32 = 20;
/// Cycles an ending thread keeps commanding an arm that is not yet at rest, at most (the
/// process is gone 2 s after it is told to end; the exit's stop had most of them).
pub const EXIT_GRACE_CYCLES: u32 = 300;
/// How far the end effector the robot reports (Desk's setting) may be from the Franka Hand the
/// controller's model has, kg.
pub const END_EFFECTOR_TOLERANCE_KG: f64 = 0.05;
/// How far the load the robot reports after `set_load` may be from the one sent, kg.
pub const LOAD_ECHO_TOLERANCE_KG: f64 = 1e-3;
/// States read after a `set_load` for the robot to report the load sent.
pub const LOAD_ECHO_STATES: u32 = 50;

/// Why the FCI control thread could not run.
#[derive(Debug, thiserror::Error)]
pub enum FciError {
    /// A configured real-time setting was refused.
    #[error(transparent)]
    Realtime(#[from] RealtimeError),
    /// `strict_realtime` is set and the machine lacks what it requires.
    #[error("[controller.fci] strict_realtime: {0}")]
    NotRealtime(String),
    /// The robot's reflex would stop what the controller allows.
    #[error(
        "[controller.fci] reflex_torque_nm[{joint}] = {reflex} Nm is not above the controller's \
         {allowed} Nm while the fingers close: the robot's reflex would stop grasps the \
         controller allows"
    )]
    ReflexBelowGrasp {
        /// The joint's index (0-based, as in the file).
        joint: usize,
        /// The configured reflex threshold, Nm.
        reflex: f64,
        /// What the controller tolerates while the fingers close, Nm.
        allowed: f64,
    },
    /// Desk's end effector is not the Franka Hand the model has: the robot would compensate
    /// another weight than the one the controller takes out of its torques.
    #[error(
        "the robot's end effector weighs {reported_kg} kg (Desk's setting), the controller's \
         model has the Franka Hand of {expected_kg} kg: set the end effector in Desk to the \
         Franka Hand"
    )]
    EndEffector {
        /// What the robot reports (`m_ee`), kg.
        reported_kg: f64,
        /// The Franka Hand's mass, kg.
        expected_kg: f64,
    },
    /// The Panda model did not load.
    #[error("arm model: {0}")]
    Model(#[from] ModelError),
    /// A setting for testing against the fake arm, with a robot that may be real.
    #[error("{0}: a test setting, refused for a robot that may be real")]
    TestSetting(String),
}

/// Refuses what only tests against the fake arm may do (a test's slow controller; the client's
/// rate limiter off) for a robot that is not on this host.
pub fn refuse_test_settings(config: &Config, pad_compute: Option<&str>) -> Result<(), FciError> {
    if let Some(us) = pad_compute {
        return Err(FciError::TestSetting(format!(
            "{} = {us} is set",
            crate::runtime::PAD_COMPUTE_ENV
        )));
    }
    let address = &config.controller.fci.robot_address;
    let host = address
        .rsplit_once(':')
        .map_or(address.as_str(), |(h, _)| h);
    let loopback = host == "localhost"
        || host
            .parse::<std::net::Ipv4Addr>()
            .is_ok_and(|ip| ip.is_loopback());
    if !config.controller.fci.rate_limiter && !loopback {
        return Err(FciError::TestSetting(format!(
            "[controller.fci] rate_limiter = false with robot_address {address:?}"
        )));
    }
    Ok(())
}

/// Refuses a robot whose end effector (Desk's setting, `state.m_ee`) is not the Franka Hand.
pub fn check_end_effector(state: &franka::RobotState) -> Result<(), FciError> {
    let expected_kg = PANDA.hand.mass_kg;
    if (state.m_ee - expected_kg).abs() <= END_EFFECTOR_TOLERANCE_KG {
        return Ok(());
    }
    Err(FciError::EndEffector {
        reported_kg: state.m_ee,
        expected_kg,
    })
}

/// Checks, before anything starts, what an FCI deployment must satisfy: the real-time audit
/// (a warning, or a refusal under `strict_realtime`) and reflex thresholds above what the
/// controller tolerates while the fingers close.
pub fn audit_realtime(config: &Config) -> Result<(), FciError> {
    let limits = MachineLimits::from_config(config);
    let reflex = config.controller.fci.reflex_torque_nm;
    for (joint, (&reflex, &allowed)) in reflex.iter().zip(&limits.closing_torque_nm).enumerate() {
        if reflex <= allowed {
            return Err(FciError::ReflexBelowGrasp {
                joint,
                reflex,
                allowed,
            });
        }
    }
    let missing = RealtimeAudit::of(&config.controller).shortfalls();
    if missing.is_empty() {
        return Ok(());
    }
    if config.controller.fci.strict_realtime {
        return Err(FciError::NotRealtime(missing.join("; ")));
    }
    for m in missing {
        tracing::warn!("not real-time: {m}");
    }
    Ok(())
}

/// Runs the FCI control thread until `running` is cleared, reconnecting to a robot that is
/// lost. Call it on the thread that controls, after [`audit_realtime`].
pub fn run_fci_control_thread(
    config: &Config,
    machine: ControlStateMachine,
    ends: RtEnds<'_>,
    running: &AtomicBool,
    hand: &HandShared,
) -> Result<ControlReport, FciError> {
    let applied = realtime::apply(&config.controller)?;
    let mut loop_ = FciLoop {
        step: CallbackStep::new(machine, ends, &config.controller.fci)?,
        hand,
        running,
        set_up_pending: true,
        recovery_waited: 0,
    };
    let period = Duration::from_millis(u64::from(config.controller.fci.reconnect_period_ms));
    let mut outage_logged = false;
    while running.load(Ordering::Relaxed) {
        let slot = &loop_.step.thread.liveness().arm;
        let robot = match slot.during(RobotCall::Connect, || connect(&config.controller.fci)) {
            Ok(robot) => robot,
            Err(e) => {
                loop_.note_overran();
                if !outage_logged {
                    tracing::warn!(address = %config.controller.fci.robot_address, "cannot reach the robot: {e}; retrying");
                    outage_logged = true;
                }
                loop_.silence_for(period);
                continue;
            }
        };
        outage_logged = false;
        restore_scheduler(&config.controller)?;
        match loop_.read(&robot) {
            Ok(first) => check_end_effector(&first)?,
            Err(e) => {
                loop_.note_overran();
                tracing::warn!("no state from the robot: {e}; retrying");
                loop_.silence_for(period);
                continue;
            }
        }
        tracing::info!(address = %config.controller.fci.robot_address, "connected to the robot (FCI v5)");
        if !config.controller.fci.rate_limiter {
            tracing::warn!(
                "franka-rs's torque-rate limiter is off: the robot judges the controller's own torques"
            );
        }
        // A robot in a reflex refuses the setters: they are tried again before each start.
        loop_.set_up_pending = true;
        match loop_.drive(&robot, &config.controller) {
            Ok(()) => break,
            Err(e) => {
                loop_.note_overran();
                tracing::warn!("lost the robot: {e}");
                // A recovery asked of the lost connection is not carried out on the next one:
                // whoever asked did not see what the robot did in between.
                let why = "the robot was lost before the recovery completed";
                loop_.step.thread.recovery_impossible(why);
            }
        }
        // Declared lost before trying again: a robot that accepts a connection and never
        // answers holds the connect (franka-rs waits for the reply without a deadline).
        loop_.silence_for(period);
    }
    let (rejected, _) = crate::runtime::ArmLink::rejected(&loop_.step.link);
    let (counters, reaction, compute) = loop_.step.thread.finish();
    Ok(ControlReport {
        counters,
        rejected,
        skipped: 0,
        reaction,
        compute,
        realtime: applied,
    })
}

/// franka-rs raises the connecting thread to SCHED_FIFO 99 whatever it is told; the
/// configured priority (or none) is put back.
fn restore_scheduler(config: &ControllerConfig) -> Result<(), FciError> {
    let result = if config.realtime_priority > 0 {
        realtime::set_fifo_priority(config.realtime_priority)
    } else {
        set_ordinary_scheduler()
    };
    result.map_err(|source| {
        FciError::Realtime(RealtimeError {
            setting: "realtime_priority",
            what: "restore the scheduling after connecting".into(),
            source,
        })
    })
}

/// What franka-rs's callback runs each cycle: the robot's state as an arm state, one
/// [`ControlThread::poll`], and the torques to send. Allocation-free.
pub struct CallbackStep<'q> {
    thread: ControlThread<'q>,
    link: CallbackLink,
    model: ArmDynamics,
    /// The robot ended external control unasked: every state carries
    /// [`error_flags::MOTION_ABORTED`] until a recovery is asked for.
    aborted: bool,
    /// Cycles in a row the state machine left unanswered.
    uncommanded: u32,
    /// Cycles since the thread was asked to end.
    ending: u32,
    /// Cycles in a row the arm has been at rest.
    at_rest: u32,
}

impl<'q> CallbackStep<'q> {
    /// A step running `machine`, with the Panda model (and `fci`'s load) for the gravity in the
    /// robot's measured torques.
    pub fn new(
        machine: ControlStateMachine,
        ends: RtEnds<'q>,
        fci: &FciConfig,
    ) -> Result<Self, ModelError> {
        let mut model = ArmDynamics::new(PANDA.chain()?);
        model.set_payload(
            PANDA
                .hand
                .flange_load(fci.load_mass_kg, fci.load_com_in_flange_m),
        );
        // The robot compensates the load in the hand once it is told of it.
        let mut machine = machine;
        machine.set_arm_takes_loads(true);
        Ok(Self {
            thread: ControlThread::new(machine, ends),
            link: CallbackLink::default(),
            model,
            aborted: false,
            uncommanded: 0,
            ending: 0,
            at_rest: 0,
        })
    }

    /// One poll with the robot's state (None: no state, the silence counts), the hand as last
    /// read, `in_control` when the state came to the torque callback; the torques the state
    /// machine commands, if it commands. Outside the callback a robot that moves or recovers
    /// is someone else's (Desk, another client): not available to this controller, so no
    /// recovery completes on it until it is idle.
    pub fn step(
        &mut self,
        state: Option<&franka::RobotState>,
        hand: HandReading,
        in_control: bool,
    ) -> Option<[f64; 7]> {
        self.step_at(state, hand, in_control, monotonic_now_ns())
    }

    /// [`CallbackStep::step`] at host time `now` (ns).
    fn step_at(
        &mut self,
        state: Option<&franka::RobotState>,
        hand: HandReading,
        in_control: bool,
        now: u64,
    ) -> Option<[f64; 7]> {
        if let Some(s) = state {
            let mut arm = arm_state_of(s, hand, &self.model, now);
            if self.aborted {
                arm.error_flags |= error_flags::MOTION_ABORTED;
            }
            let someone_elses = matches!(
                s.robot_mode,
                RobotMode::Move | RobotMode::AutomaticErrorRecovery
            );
            if !in_control && someone_elses {
                arm.error_flags |= error_flags::USER_STOPPED;
            }
            self.link.offer(arm);
        }
        // Outside a control session the robot's success window (0 then) is not this
        // controller's, and whatever is computed is not sent: the window is judged again after
        // 100 commands sent in a row (before the poll, so it does not judge this state).
        if !in_control {
            self.thread.command_not_sent();
        }
        let Ok(_) = self.thread.poll(&mut self.link, now);
        if !in_control {
            self.thread.command_not_sent();
        }
        self.link.take_command().map(|c| c.tau)
    }

    /// The torque callback's answer to `state`: the state machine's torques, the robot's last
    /// ones for a cycle it leaves unanswered (as a lost command), and the motion finished (the
    /// robot takes the arm) when it has nothing left to command, has left
    /// [`MAX_UNCOMMANDED_CYCLES`] unanswered, or the thread ends (at rest for [`REST_CYCLES`],
    /// or after [`EXIT_GRACE_CYCLES`]). A recovery asked for while the robot
    /// is under control has nothing of the robot's to recover: the state machine recovers by
    /// itself.
    pub fn torques(
        &mut self,
        state: &franka::RobotState,
        hand: HandReading,
        running: bool,
    ) -> Torques {
        // The robot answered: the Move started, or the state waited for came.
        let slot = &self.thread.liveness().arm;
        slot.leave();
        let now = monotonic_now_ns();
        let command = self.step_at(Some(state), hand, true, now);
        let _ = self.thread.take_recovery_request();
        let torques = match command {
            Some(tau) => {
                self.uncommanded = 0;
                Torques::new(tau)
            }
            None => {
                self.uncommanded += 1;
                Torques::new(state.tau_J_d)
            }
        };
        if !running {
            self.ending += 1;
        }
        if state.dq.iter().all(|v| v.abs() < REST_VELOCITY_RAD_PER_S) {
            self.at_rest += 1;
        } else {
            self.at_rest = 0;
        }
        let abandoned = command.is_none() && !self.thread.machine().has_setpoint();
        // The robot takes a new load only between motions: told at rest.
        let new_load =
            self.thread.machine().load_change_at_rest().is_some() && self.at_rest >= REST_CYCLES;
        let hand_over = abandoned
            || new_load
            || self.uncommanded > MAX_UNCOMMANDED_CYCLES
            || (!running && (self.at_rest >= REST_CYCLES || self.ending > EXIT_GRACE_CYCLES));
        // Until the next callback the thread waits on the robot: its answer to the end of the
        // motion, or its next state.
        let wait = if hand_over {
            RobotCall::FinishMotion
        } else {
            RobotCall::NextState
        };
        slot.enter(wait, now);
        if hand_over {
            franka::motion_finished(torques)
        } else {
            torques
        }
    }

    /// The robot ended external control unasked: latched until [`CallbackStep::recovered`].
    /// A recovery still pending cannot complete by itself now, and is refused saying `why`.
    pub fn robot_aborted(&mut self, why: &'static str) {
        self.aborted = true;
        self.thread.recovery_impossible(why);
    }

    /// The robot was recovered (or was ready) when a recovery was asked for: the latched
    /// abort is cleared, and the state machine recovers once the robot's states are clean.
    pub fn recovered(&mut self) {
        self.aborted = false;
    }

    /// A new motion starts: nothing left unanswered yet, and the arm's rest counted anew (a
    /// change still pending is not handed over on the first cycle).
    fn starting(&mut self) {
        self.uncommanded = 0;
        self.at_rest = 0;
    }

    /// The control thread (for its state machine and counters).
    pub fn thread(&self) -> &ControlThread<'q> {
        &self.thread
    }
}

/// The control thread and what it reads beside the robot.
struct FciLoop<'a, 'q> {
    step: CallbackStep<'q>,
    hand: &'a HandShared,
    running: &'a AtomicBool,
    /// The robot has not taken the configured set-up since it was connected.
    set_up_pending: bool,
    /// Robot states the recovery asked for has waited for the robot ([`RecoveryStep::Wait`]).
    recovery_waited: u32,
}

impl FciLoop<'_, '_> {
    /// No robot for `period`: the state machine is polled without states (so it declares the
    /// arm lost after its time-out and hears requests).
    fn silence_for(&mut self, period: Duration) {
        let until = Instant::now() + period;
        while self.running.load(Ordering::Relaxed) && Instant::now() < until {
            self.step.step(None, self.hand.reading(), false);
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    /// A call to the robot that failed after its deadline (the io side cut its connection for
    /// it) is the robot not answering it: latched, naming the call.
    fn note_overran(&mut self) {
        if let Some(call) = self.step.thread.liveness().arm.take_overran() {
            tracing::error!("the robot did not answer {} in time", call.name());
            self.step.thread.robot_not_answering(call);
        }
    }

    /// One state of `robot` outside a motion (named `read_once` while it waits).
    fn read(&self, robot: &Robot) -> FrankaResult<franka::RobotState> {
        let slot = &self.step.thread.liveness().arm;
        slot.during(RobotCall::ReadOnce, || robot.read_once())
    }

    /// Reads and controls `robot` until the thread is to end (Ok) or the robot is lost.
    fn drive(&mut self, robot: &Robot, config: &ControllerConfig) -> FrankaResult<()> {
        self.recovery_waited = 0;
        loop {
            if !self.read_until_commanded(robot, config)? {
                return Ok(());
            }
            self.step.starting();
            let slot = &self.step.thread.liveness().arm;
            slot.enter(RobotCall::Move, monotonic_now_ns());
            let (step, hand, running) = (&mut self.step, self.hand, self.running);
            let result = robot.control_torques(
                |state, _period| {
                    step.torques(state, hand.reading(), running.load(Ordering::Relaxed))
                },
                config.fci.rate_limiter,
                MAX_CUTOFF_FREQUENCY,
            );
            slot.leave_at(monotonic_now_ns());
            match result {
                Ok(()) => {}
                Err(FrankaError::Control(e)) => {
                    let names = RobotErrorNames(&e.last_motion_errors.0);
                    tracing::warn!(errors = %names, move_status = ?e.move_status, "the robot ended the motion: {}", e.message);
                    self.step.robot_aborted("the robot ended the motion before the recovery completed (its log says why)");
                }
                Err(FrankaError::Command(e)) => {
                    tracing::warn!("the robot refused torque control: {e}");
                    self.step.robot_aborted(
                        "the robot refused torque control before the recovery completed",
                    );
                }
                Err(e) => return Err(e),
            }
        }
    }

    /// Reads states until the state machine commands the arm and the robot is idle, set up,
    /// told of the load in the hand and ready for a motion (true), or the thread is to end
    /// (false). Carries out a requested recovery.
    fn read_until_commanded(
        &mut self,
        robot: &Robot,
        config: &ControllerConfig,
    ) -> FrankaResult<bool> {
        while self.running.load(Ordering::Relaxed) {
            let state = self.read(robot)?;
            let commanded = self
                .step
                .step(Some(&state), self.hand.reading(), false)
                .is_some();
            // After the state machine has seen this state (a reflex is latched before it is
            // recovered from).
            self.recover_if_asked(robot, state.robot_mode)?;
            if commanded && state.robot_mode == RobotMode::Idle && self.set_up(robot, config)? {
                return Ok(true);
            }
        }
        Ok(false)
    }

    /// Sets the robot up if it has not been since it was connected, or tells it of a new load
    /// in the hand; a refusal is latched as an abort (the state machine faults and waits for
    /// `Recover`, after which it is tried again).
    fn set_up(&mut self, robot: &Robot, config: &ControllerConfig) -> FrankaResult<bool> {
        let load = *self.step.thread.machine().load();
        let held = load.held();
        // Only with the plan at rest: a load that changed mid-motion waits for its end.
        let change = self.step.thread.machine().load_change_at_rest();
        let slot = &self.step.thread.liveness().arm;
        let result = if self.set_up_pending {
            set_up(robot, config, held.as_ref(), slot)
        } else if change.is_some() {
            tracing::info!(
                mass_kg = held.map_or(0.0, |p| p.mass),
                "telling the robot the load in the hand"
            );
            send_load(robot, &config.fci, held.as_ref(), slot)
        } else {
            return Ok(true);
        };
        // The states the set-up kept this thread from reading are no loss: the robot held the
        // arm.
        self.step.thread.rebase();
        match result {
            Ok(()) => {
                let sent = RobotLoad::of(&config.fci, held.as_ref());
                if !self.robot_reports(robot, &sent)? {
                    tracing::error!(sent = ?sent, "the robot does not report the load it was sent");
                    self.step
                        .robot_aborted("the robot does not report the load it was sent");
                    return Ok(false);
                }
                self.set_up_pending = false;
                // The set-up sent the load held now, pending or not.
                if let Some(change) = load.pending() {
                    self.step.thread.load_taken(change);
                }
                Ok(true)
            }
            Err(FrankaError::Command(e)) => {
                tracing::error!("the robot refused its set-up or a load: {e}");
                self.step
                    .robot_aborted("the robot refused its set-up or a load");
                Ok(false)
            }
            Err(e) => Err(e),
        }
    }

    /// Whether the robot reports carrying `sent` (mass and centre of mass) within
    /// [`LOAD_ECHO_TOLERANCE_KG`] and 1 mm, in one of its next [`LOAD_ECHO_STATES`] states
    /// (each also stepped through the state machine).
    fn robot_reports(&mut self, robot: &Robot, sent: &RobotLoad) -> FrankaResult<bool> {
        for _ in 0..LOAD_ECHO_STATES {
            let state = self.read(robot)?;
            self.step.step(Some(&state), self.hand.reading(), false);
            let com_off = (0..3)
                .map(|i| (state.F_x_Cload[i] - sent.com_in_flange_m[i]).abs())
                .fold(0.0, f64::max);
            if (state.m_load - sent.mass_kg).abs() <= LOAD_ECHO_TOLERANCE_KG && com_off <= 1e-3 {
                return Ok(true);
            }
        }
        Ok(false)
    }

    /// A recovery the state machine asked for, carried out as the robot's `mode` now allows
    /// ([`RecoveryStep`]). Only a ready or recovered robot clears a latched abort; a request
    /// the robot cannot carry out (or refuses) is spent and fails saying why, so a later
    /// release needs a new `Recover`.
    fn recover_if_asked(&mut self, robot: &Robot, mode: RobotMode) -> FrankaResult<()> {
        if !self.step.thread.recovery_requested() {
            self.recovery_waited = 0;
            return Ok(());
        }
        let step = RecoveryStep::for_mode(mode, self.recovery_waited);
        if step == RecoveryStep::Wait {
            self.recovery_waited += 1;
            return Ok(());
        }
        self.recovery_waited = 0;
        self.step.thread.take_recovery_request();
        let why = match step {
            RecoveryStep::Ready | RecoveryStep::Wait => None,
            RecoveryStep::AutomaticRecovery => {
                tracing::info!("automatic error recovery");
                let slot = &self.step.thread.liveness().arm;
                let result = slot.during(RobotCall::AutomaticErrorRecovery, || {
                    robot.automatic_error_recovery()
                });
                self.step.thread.rebase();
                match result {
                    Ok(()) => None,
                    Err(FrankaError::Command(e)) => {
                        tracing::warn!("the robot refused to recover: {e}");
                        Some("the robot refused its automatic error recovery (its log says why)")
                    }
                    // Lost: the request is refused with the connection (`run_fci_control_thread`),
                    // so a robot recovered later (from Desk, say) is not taken over on it.
                    Err(e) => return Err(e),
                }
            }
            RecoveryStep::Impossible(why) => Some(why),
        };
        match why {
            None => self.step.recovered(),
            Some(why) => {
                tracing::warn!(?mode, "the robot cannot be recovered from here: {why}");
                self.step.thread.recovery_impossible(why);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;
