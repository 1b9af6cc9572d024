//! The controller's state machine: one arm state in, at most one torque command and a few
//! events out. No I/O, no allocation, no locks: the same type runs on the 1 kHz thread, in the
//! tests and in the benchmarks.
//!
//! Modes and their transitions (every one is a named event and unit-tested):
//!
//! ```text
//!   Idle ──first state──▶ Holding ──Start──▶ Moving ──done──▶ Holding
//!                          ▲   ▲                 │ Preempt, Stop
//!                          │   │                 ▼
//!                          │   └──at rest──── Stopping ──at rest, after a Stop──▶ Stopped
//!                          └──────────────────────────────Resume─────────────────────┘
//!   any ──fault──▶ Fault (latched) ──Recover, arm healthy──▶ Holding (Stopped under a Stop)
//! ```
//!
//! An operator's [`Command::Stop`] latches: the arm is brought to rest and held there, the
//! motion queued behind a preemption and a pending recovery are cancelled, and every
//! [`Command::Start`] is refused until [`Command::Resume`], also across a fault and its
//! recovery. A [`Command::Preempt`] (the dispatcher making way for the next request) latches
//! nothing.
//!
//! Faults: an arm error flag; the state sequence or clock going backwards (arm restarted) or
//! jumping by more than tolerated; no state for the configured time-out; an invalid state; a
//! torque that is not finite or not within the limits; a following error or an external torque
//! beyond its bound. In a fault the controller decelerates from the *measured* state on a
//! jerk-bounded stop and holds where it comes to rest, with the torque filter reset, or, when
//! the arm has braked itself, commands nothing at all; it accepts only [`Command::Recover`].
//!
//! Continuity: a motion starts only from the configuration held at rest, exactly where it was
//! planned from; a stop decelerates from the desired position, velocity and acceleration, so
//! the setpoint never jumps.

mod continuity;
mod events;
mod external_torque;
mod faults;
mod held_load;
mod running;
mod stopping;

pub use continuity::{Continuity, StateContinuity};
pub use events::{Command, Event, Events, FaultRecord, Motion, Outcome, Refusal, Snapshot};
pub use external_torque::ExternalTorque;
pub use held_load::{
    HeldLoad, LOAD_TAKE_TIMEOUT_S, LoadChange, LoadEstimate, MAX_LOAD_KG, MAX_RESIDUAL_NM,
    MAX_WEIGHING_VELOCITY_RAD_PER_S, MIN_LOAD_KG, Weighing, identify,
};
pub use running::{
    FINGER_MOTION_M, FINGERS_STILL_S, OPEN_TIMEOUT_S, SETTLE_TIMEOUT_S, SETTLE_TOLERANCE_RAD,
    TARE_ATTEMPTS,
};

/// While the fingers close on an object, seen moving, the external-torque thresholds of the
/// shoulder and elbow joints (1 to 4) are this many times the configured ones, at most
/// [`GRASP_CONTACT_TORQUE_CAP`] of the joint's torque limit: a TCP a few millimetres off the
/// object's axis turns part of the grasp force into a push on the hand, which is the object's
/// reaction, not a collision (docs/safety.md). They are the configured ones again once the
/// fingers have stopped ([`running::FINGERS_STILL_S`]) and while the grasp is checked; the wrist
/// joints (5 to 7, rated 12 Nm) keep theirs throughout.
pub const GRASP_CONTACT_TORQUE_FACTOR: f64 = 2.5;
/// See [`GRASP_CONTACT_TORQUE_FACTOR`]: a fraction of the joint's torque limit.
pub const GRASP_CONTACT_TORQUE_CAP: f64 = 0.8;
/// See [`GRASP_CONTACT_TORQUE_FACTOR`]: joints 1 to this one.
pub const GRASP_CONTACT_JOINTS: usize = 4;

use crate::JointImpedance;
use crate::motion::{JointLimits, JointSample, StopProfile};
use igrasp_config::Config;
use robot_model::{ArmDynamics, DOF, ModelError, PANDA};
use running::Running;
use shm_types::{ArmState, ControllerMode, FaultCode, GripperAction, TorqueCommand};

/// A plan starts only where the arm is held, to within this, rad.
pub const START_TOLERANCE_RAD: f64 = 1e-6;
/// A stop is done once every joint of the arm moves slower than this, rad/s.
pub const REST_VELOCITY_RAD_PER_S: f64 = 0.01;
/// Cycles in a row the arm must stay below the rest velocity (a velocity that only crosses zero
/// while the arm settles is not rest).
pub const REST_CYCLES: u32 = 30;
/// How long after its profile a stop waits for the arm to come to rest, s.
pub const REST_TIMEOUT_S: f64 = 1.0;

/// The bounds the state machine enforces, from the configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MachineLimits {
    /// Largest |q_desired - q| per joint, rad.
    pub following_error_rad: [f64; DOF],
    /// Largest external torque per joint, Nm.
    pub external_torque_nm: [f64; DOF],
    /// Largest external torque per joint while the fingers close on an object, Nm: see
    /// [`GRASP_CONTACT_TORQUE_FACTOR`].
    pub closing_torque_nm: [f64; DOF],
    /// Largest tolerated run of lost states.
    pub max_gap: u64,
    /// Longest silence of the arm, ns.
    pub arm_lost_ns: u64,
    /// Fewest commands of the robot's window that must have arrived, fraction (0: no check).
    pub min_command_success_rate: f64,
    /// Limits of every stop (the robot's, unscaled).
    pub stop: JointLimits,
    /// Fraction of the stiffness the arm is held with after a contact fault, in (0, 1].
    pub contact_hold_fraction: f64,
}

impl MachineLimits {
    /// The configured bounds.
    pub fn from_config(config: &Config) -> Self {
        let c = &config.controller;
        Self {
            following_error_rad: c.following_error_rad,
            external_torque_nm: c.external_torque_threshold_nm,
            closing_torque_nm: core::array::from_fn(|i| {
                let t = c.external_torque_threshold_nm[i];
                if i < GRASP_CONTACT_JOINTS {
                    let cap = GRASP_CONTACT_TORQUE_CAP * config.robot.tau_max_nm[i];
                    (GRASP_CONTACT_TORQUE_FACTOR * t).min(cap).max(t)
                } else {
                    t
                }
            }),
            max_gap: u64::from(c.max_lost_commands),
            arm_lost_ns: u64::from(c.arm_lost_timeout_ms) * 1_000_000,
            min_command_success_rate: c.min_command_success_rate,
            stop: JointLimits::from_config(&config.robot, 1.0),
            contact_hold_fraction: c.contact_hold_stiffness_fraction,
        }
    }
}

/// What the desired state comes from. Inline, not boxed: a stop is planned on the control
/// path, which must not allocate.
#[derive(Debug)]
#[allow(clippy::large_enum_variant)]
enum Setpoint {
    Hold([f64; DOF]),
    Plan(Running),
    Stop { profile: StopProfile, t_s: f64 },
}

/// The controller's per-cycle state machine.
pub struct ControlStateMachine {
    limits: MachineLimits,
    law: JointImpedance,
    model: ArmDynamics,
    mode: ControllerMode,
    /// `None`: not commanding (no arm yet, or the arm braked itself).
    setpoint: Option<Setpoint>,
    fault: Option<FaultRecord>,
    recovering: Option<u64>,
    /// A stop is waiting for rest; robot time since it began, s.
    stopping_s: Option<f64>,
    /// When the stop waiting for rest gives up on the arm settling, s after it began.
    stop_deadline_s: f64,
    /// Cycles in a row the arm has been below the rest velocity.
    still_cycles: u32,
    /// A motion planned from where the running stop comes to rest, started when it gets there.
    queued: Option<Motion>,
    /// An operator's stop is in force: motions are refused until a resume.
    stop_latched: bool,
    /// Faults raised since start (a recovery names the count it saw).
    faults_raised: u64,
    /// Commands produced in a row (for consecutive states, none withheld, none computed outside
    /// a control session: see [`ControlStateMachine::command_not_sent`]): once they fill the
    /// robot's success window, its rate measures this controller.
    commanded_in_a_row: u64,
    continuity: StateContinuity,
    observer: ExternalTorque,
    last: Option<ArmState>,
    /// Measured acceleration by differencing the last two states, rad/s^2 (0 after a gap).
    measured_ddq: [f64; DOF],
    /// Robot time of the step [`ControlStateMachine::observe`] is to look at, ns.
    observed_dt_ns: Option<u64>,
    desired: JointSample,
    retired: heapless::Vec<Motion, 4>,
    load: HeldLoad,
}

fn rest(q: [f64; DOF]) -> JointSample {
    JointSample {
        q,
        dq: [0.0; DOF],
        ddq: [0.0; DOF],
    }
}

/// Stop the fingers where they are.
fn gripper_stop(request_id: u64) -> Event {
    Event::Gripper {
        request_id,
        action: GripperAction::Stop,
        width_m: 0.0,
        force_n: 0.0,
    }
}

/// The refusal of a plan that starts at `start` when the setpoint rests at `at` (rad), if they
/// differ by more than [`START_TOLERANCE_RAD`].
fn start_mismatch(start: &[f64; DOF], at: &[f64; DOF]) -> Option<Refusal> {
    let (joint, by_rad) = largest((0..DOF).map(|i| (start[i] - at[i]).abs()));
    (by_rad > START_TOLERANCE_RAD).then_some(Refusal::StartMismatch {
        joint: joint as u8 + 1,
        by_rad,
    })
}

/// Index (0-based) and value of the largest element.
fn largest(values: impl Iterator<Item = f64>) -> (usize, f64) {
    values.enumerate().fold(
        (0, f64::NEG_INFINITY),
        |best, v| if v.1 > best.1 { v } else { best },
    )
}

impl ControlStateMachine {
    /// A state machine with the configured gains and bounds and the project's Panda model.
    pub fn new(config: &Config) -> Result<Self, ModelError> {
        Ok(Self::with_model(config, ArmDynamics::new(PANDA.chain()?)))
    }

    /// A state machine with `model`'s dynamics.
    pub fn with_model(config: &Config, model: ArmDynamics) -> Self {
        Self {
            limits: MachineLimits::from_config(config),
            law: JointImpedance::new(config),
            model,
            mode: ControllerMode::Idle,
            setpoint: None,
            fault: None,
            recovering: None,
            stopping_s: None,
            stop_deadline_s: 0.0,
            still_cycles: 0,
            queued: None,
            stop_latched: false,
            faults_raised: 0,
            commanded_in_a_row: 0,
            continuity: StateContinuity::new(),
            observer: ExternalTorque::new(),
            last: None,
            measured_ddq: [0.0; DOF],
            observed_dt_ns: None,
            desired: rest([0.0; DOF]),
            retired: heapless::Vec::new(),
            load: HeldLoad::new(false),
        }
    }

    /// Tells the machine that the arm compensates loads itself and must be told of each new
    /// one (a Panda over FCI): a plan then waits at the next rest point after a change until
    /// [`ControlStateMachine::load_taken`]. Set before the first motion.
    pub fn set_arm_takes_loads(&mut self, takes: bool) {
        self.load = HeldLoad::new(takes);
    }

    /// What the hand holds, and whether the arm has been told.
    pub fn load(&self) -> &HeldLoad {
        &self.load
    }

    /// The external torque estimated last, Nm per joint: what the arm measures beyond the
    /// motion and the load in the hand.
    pub fn external_torque_nm(&self) -> [f64; DOF] {
        self.observer.latest()
    }

    /// The arm has taken `change` (it carries that load itself from now on).
    pub fn load_taken(&mut self, change: LoadChange) {
        self.load.taken(change);
    }

    /// The load change the arm has yet to take, once the setpoint is at rest: the moment an
    /// arm that takes loads only between motions may be told (a plan waits at its next rest
    /// point for it).
    pub fn load_change_at_rest(&self) -> Option<LoadChange> {
        let d = &self.desired;
        let at_rest = d.dq.iter().chain(&d.ddq).all(|v| *v == 0.0);
        self.load.pending().filter(|_| at_rest)
    }

    /// The mode.
    pub fn mode(&self) -> ControllerMode {
        self.mode
    }

    /// The latched fault.
    pub fn fault(&self) -> Option<FaultRecord> {
        self.fault
    }

    /// The fraction of the configured stiffness the arm is held with (below 1 in the
    /// compliant hold after a contact fault).
    pub fn stiffness_fraction(&self) -> f64 {
        self.law.compliance()
    }

    /// Whether an operator's stop is in force (until [`Command::Resume`]).
    pub fn stop_latched(&self) -> bool {
        self.stop_latched
    }

    /// The mode of a healthy machine holding at rest: [`ControllerMode::Stopped`] while an
    /// operator's stop is in force.
    fn held_mode(&self) -> ControllerMode {
        if self.stop_latched {
            ControllerMode::Stopped
        } else {
            ControllerMode::Holding
        }
    }

    /// Whether the machine has something to command (a hold, a plan or a stop): false before
    /// the first state and once a fault has left the arm to its brakes.
    pub fn has_setpoint(&self) -> bool {
        self.setpoint.is_some()
    }

    /// Faults raised since start.
    pub fn faults_raised(&self) -> u64 {
        self.faults_raised
    }

    /// The request of the running motion.
    pub fn running(&self) -> Option<u64> {
        match &self.setpoint {
            Some(Setpoint::Plan(r)) => Some(r.request_id()),
            _ => None,
        }
    }

    /// The desired joint state of the last cycle.
    pub fn desired(&self) -> JointSample {
        self.desired
    }

    /// A motion that ended or was cancelled, for the caller to free off the control path.
    pub fn take_retired(&mut self) -> Option<Motion> {
        self.retired.pop()
    }

    /// What the operator sees.
    pub fn snapshot(&self) -> Snapshot {
        let last = self.last.unwrap_or_default();
        let at_rest = self
            .desired
            .dq
            .iter()
            .chain(&self.desired.ddq)
            .all(|v| *v == 0.0);
        Snapshot {
            mode: self.mode,
            fault: self.fault,
            stopped: self.stop_latched,
            taken_ns: 0,
            request_id: self.running().unwrap_or(0),
            arm_seq: last.seq,
            q: last.q,
            q_desired: self.desired.q,
            at_rest,
            gripper_width_m: last.gripper_width_m,
            grasped: last.grasped == 1,
            arm_flags: last.error_flags,
            lost_states: self.continuity.lost(),
            rejected_states: 0,
        }
    }

    fn set_mode(&mut self, mode: ControllerMode, events: &mut Events) {
        if self.mode != mode {
            self.mode = mode;
            let _ = events.push(Event::ModeChanged { mode });
        }
    }

    fn retire(&mut self, motion: Motion) {
        // The caller drains this every cycle; should it not, freeing here is the lesser evil.
        let _ = self.retired.push(motion);
    }

    /// The next state starts a new baseline: states went unread for a while with the arm in
    /// the robot's own hands (between motions over FCI, during a blocking set-up or recovery),
    /// so the gap is no loss. Never to be called while this machine commands the arm.
    pub fn rebase(&mut self) {
        self.continuity.reset();
        self.commanded_in_a_row = 0;
    }

    /// The command for the last state did not reach the arm (it was computed while the robot
    /// was not under this controller's control): the robot's success window is no measure of
    /// this controller until it has sent 100 commands in a row again. Allocation-free.
    pub fn command_not_sent(&mut self) {
        self.commanded_in_a_row = 0;
    }

    /// Handles a request. Allocation-free (a refused or cancelled motion is kept for
    /// [`ControlStateMachine::take_retired`]).
    pub fn apply(&mut self, command: Command) -> Events {
        let mut events = Events::new();
        match command {
            Command::Start(motion) => self.start(motion, &mut events),
            Command::Stop => {
                self.stop_latched = true;
                if let Some(request_id) = self.recovering.take() {
                    // Nothing the operator asked before the stop runs after it.
                    let why = Refusal::Stopped;
                    let _ = events.push(Event::Refused { request_id, why });
                }
                self.stop(&mut events);
            }
            Command::Preempt => self.stop(&mut events),
            Command::Fault(fault) => self.raise_found(fault, &mut events),
            Command::Resume { request_id } => {
                self.stop_latched = false;
                if self.mode == ControllerMode::Stopped {
                    self.set_mode(ControllerMode::Holding, &mut events);
                }
                let at = self.desired.q;
                let _ = events.push(Event::Resumed { request_id, at });
            }
            Command::Recover {
                request_id,
                faults_seen,
                ..
            } => {
                if self.fault.is_some() && faults_seen != self.faults_raised {
                    // Asked before a newer fault was raised: that one was not seen by whoever
                    // asked, and must not be cleared by this request.
                    let why = Refusal::StaleRecovery;
                    let _ = events.push(Event::Refused { request_id, why });
                } else if self.fault.is_none() {
                    let at = self.desired.q;
                    let _ = events.push(Event::Recovered { request_id, at });
                } else {
                    // Recovery completes at the next healthy state (the arm may need to clear
                    // its own reflex first; asking a healthy arm is harmless).
                    self.recovering = Some(request_id);
                    let _ = events.push(Event::RecoverArm { request_id });
                }
            }
        }
        events
    }

    /// A fault found outside the control step (the control thread stalled, the robot not
    /// answering a call): latched like any other; one found while a recovery is pending is the
    /// one latched from then on, and that recovery is refused (what it was to recover from is
    /// not what holds the arm now). Allocation-free.
    pub fn raise_found(&mut self, fault: FaultRecord, events: &mut Events) {
        if self.fault.is_some()
            && let Some(request_id) = self.recovering.take()
        {
            let why = Refusal::InFault(fault.code);
            let _ = events.push(Event::Refused { request_id, why });
            self.fault = None;
        }
        let last = self.last;
        self.raise(fault, last.as_ref(), events);
    }

    /// Whether a recovery waits for a healthy state.
    pub fn recovery_pending(&self) -> bool {
        self.recovering.is_some()
    }

    /// The arm cannot carry out the recovery asked for last (`why`): that request is refused,
    /// and the fault stays latched (a later healthy state recovers nothing by itself).
    pub fn recovery_impossible(&mut self, why: &'static str) -> Events {
        let mut events = Events::new();
        if let Some(request_id) = self.recovering.take() {
            let why = Refusal::RecoveryImpossible { why };
            let _ = events.push(Event::Refused { request_id, why });
        }
        events
    }

    fn start(&mut self, motion: Motion, events: &mut Events) {
        let request_id = motion.request_id;
        let refusal = match (&self.setpoint, self.fault) {
            (_, Some(f)) => Some(Refusal::InFault(f.code)),
            _ if self.stop_latched => Some(Refusal::Stopped),
            (None, None) => Some(Refusal::NoArm),
            (Some(Setpoint::Plan(_)), None) => Some(Refusal::Busy),
            (Some(Setpoint::Stop { profile, .. }), None) => {
                // Planned from where this stop comes to rest: it starts there, the moment the
                // setpoint arrives (a preemption without a pause). Anything else waits.
                let mismatch = start_mismatch(&motion.task.start(), &profile.rest());
                if mismatch.is_some() {
                    mismatch
                } else {
                    if let Some(older) = self.queued.replace(motion) {
                        let why = Refusal::Busy;
                        let _ = events.push(Event::Refused {
                            request_id: older.request_id,
                            why,
                        });
                        self.retire(older);
                    }
                    return;
                }
            }
            (Some(Setpoint::Hold(q)), None) => start_mismatch(&motion.task.start(), q),
        };
        if let Some(why) = refusal {
            let _ = events.push(Event::Refused { request_id, why });
            self.retire(motion);
            return;
        }
        // A motion started at the rest of a preemption ends that stop (the setpoint is at rest;
        // an operator's stop never has a motion started behind it before it is answered).
        if let Some(stop_s) = self.stopping_s.take() {
            let at = self.desired.q;
            let _ = events.push(Event::Stopped {
                stop_s,
                at,
                settled: true,
            });
        }
        self.setpoint = Some(Setpoint::Plan(Running::new(motion)));
        let _ = events.push(Event::Started { request_id });
        self.set_mode(ControllerMode::Moving, events);
    }

    /// The torque command answering `state` (none when not commanding) and what happened:
    /// [`ControlStateMachine::command`] then [`ControlStateMachine::observe`]. `state` has passed
    /// validation. Allocation-free.
    pub fn process(&mut self, state: &ArmState) -> (Option<TorqueCommand>, Events) {
        let (command, mut events) = self.command(state);
        for e in self.observe(state) {
            let _ = events.push(e);
        }
        (command, events)
    }

    /// The command answering `state`: everything that must happen before it is sent (stream
    /// continuity, the arm's flags, the setpoint, the following error, the law and the command
    /// check). The control thread sends the command, then calls [`ControlStateMachine::observe`].
    pub fn command(&mut self, state: &ArmState) -> (Option<TorqueCommand>, Events) {
        let mut events = Events::new();
        let command = self.command_into(state, &mut events);
        (command, events)
    }

    /// [`ControlStateMachine::command`], adding its events to `events` (the control thread
    /// keeps one buffer rather than moving a new one out of every cycle).
    pub fn command_into(&mut self, state: &ArmState, events: &mut Events) -> Option<TorqueCommand> {
        let command = self.command_for(state, events);
        self.commanded_in_a_row = match command {
            Some(_) => self.commanded_in_a_row.saturating_add(1),
            None => 0,
        };
        command
    }

    fn command_for(&mut self, state: &ArmState, events: &mut Events) -> Option<TorqueCommand> {
        let continuity = self.continuity.observe(state, self.limits.max_gap);
        // The measured acceleration, from consecutive states only (a brake after a gap starts
        // from zero acceleration, not from a stale one).
        self.measured_ddq = match (continuity, self.last) {
            (Continuity::Next { lost: 0, dt_ns }, Some(last)) => {
                core::array::from_fn(|i| (state.dq[i] - last.dq[i]) / (dt_ns as f64 * 1e-9))
            }
            _ => [0.0; DOF],
        };
        let dt_ns = match continuity {
            Continuity::First => 0,
            Continuity::Next { dt_ns, .. } => dt_ns,
            Continuity::Repeated => {
                self.observed_dt_ns = None;
                return None;
            }
            Continuity::Restarted { previous_seq, seq } => {
                let mut f = FaultRecord::plain(FaultCode::ArmRestarted);
                (f.value, f.limit) = (seq as f64, previous_seq as f64);
                self.raise(f, None, events);
                // Even under an older fault: a restarted arm is never commanded from a setpoint
                // of its previous session.
                self.setpoint = None;
                0
            }
            Continuity::Gap { missing } => {
                let mut f = FaultRecord::plain(FaultCode::StateGap);
                (f.value, f.limit) = (missing as f64, self.limits.max_gap as f64);
                let was_faulted = self.fault.is_some();
                self.raise(f, Some(state), events);
                if was_faulted && self.setpoint.is_some() {
                    // Under an older fault, hold where the arm is now, not where it was.
                    self.law.reset();
                    self.setpoint = Some(Setpoint::Hold(state.q));
                }
                0
            }
        };
        self.observed_dt_ns = Some(dt_ns);
        self.last = Some(*state);
        // Whatever the hand let go of (opened, or the object slipped out) is no load any more.
        if let Some(dropped) = self.load.note_hand(state.grasped, state.gripper_width_m) {
            let _ = events.push(Event::LoadReleased {
                request_id: self.running().unwrap_or(0),
                mass_kg: dropped.mass,
            });
        }
        if state.error_flags != 0 {
            let mut f = FaultRecord::plain(FaultCode::ArmReflex);
            f.arm_flags = state.error_flags;
            self.raise(f, Some(state), events);
            // The arm has braked: never command it until it is recovered.
            self.setpoint = None;
        }
        self.command_loss(state, events);
        let braking = matches!(self.setpoint, Some(Setpoint::Stop { .. }));
        if self.fault.is_some() && self.recovering.is_some() && state.error_flags == 0 && !braking {
            self.recover(state, events);
        }
        if self.setpoint.is_none() && self.fault.is_none() {
            // The first state (or the first after a recovery): hold where the arm is.
            self.setpoint = Some(Setpoint::Hold(state.q));
            self.set_mode(self.held_mode(), events);
        }
        let dt_s = dt_ns as f64 * 1e-9;
        let desired = self.advance(dt_s, state, events);
        self.track_stop(dt_s, state, events);
        let desired = desired?;
        self.desired = desired;
        if self.following_error(state, events) {
            // Brake from the measured state this very cycle, not towards the old setpoint.
            match self.advance(0.0, state, events) {
                Some(d) => self.desired = d,
                None => return None,
            }
        }
        let d = self.desired;
        let coriolis = self.model.coriolis(&state.q, &state.dq);
        // The load in the hand, as far as the arm does not carry it itself.
        let carry = self.load.feedforward(&self.model, &state.q);
        let feedforward: [f64; DOF] = core::array::from_fn(|i| coriolis[i] + carry[i]);
        // Damping acts on the velocity error, so a moving setpoint is not braked.
        let dq_error: [f64; DOF] = core::array::from_fn(|i| state.dq[i] - d.dq[i]);
        let step_ns = if dt_ns == 0 {
            PANDA.interface.control_period_ns
        } else {
            dt_ns
        };
        let tau = match self.law.process(
            &d.q,
            &state.q,
            &dq_error,
            &feedforward,
            &state.tau_commanded,
            step_ns,
        ) {
            Ok(tau) => tau,
            Err(e) => {
                let mut f = FaultRecord::plain(FaultCode::BadCommand);
                f.joint = e.joint as u8;
                f.value = f64::NAN;
                self.raise(f, Some(state), events);
                return None;
            }
        };
        if let Some(f) = self.check_command(&tau, &state.tau_commanded, step_ns) {
            self.raise(f, Some(state), events);
            return None;
        }
        let command = TorqueCommand {
            state_seq: state.seq,
            published_ns: 0,
            tau,
        };
        Some(command)
    }

    /// After the command answering `state` was sent: the external-torque estimate (the model's
    /// inverse dynamics of the last step), which faults from the next cycle on. Allocation-free.
    pub fn observe(&mut self, state: &ArmState) -> Events {
        let mut events = Events::new();
        self.observe_into(state, &mut events);
        events
    }

    /// [`ControlStateMachine::observe`], adding its events to `events`.
    pub fn observe_into(&mut self, state: &ArmState, events: &mut Events) {
        let Some(dt_ns) = self.observed_dt_ns.take() else {
            return;
        };
        let external = self.observer.update(
            &self.model,
            &self.load,
            state,
            dt_ns,
            PANDA.interface.control_period_ns,
        );
        if self.fault.is_some() || self.setpoint.is_none() {
            return;
        }
        if let Some(tau_ext) = external {
            let l = &self.limits;
            let closing =
                matches!(&self.setpoint, Some(Setpoint::Plan(r)) if r.closing_on_object());
            let threshold = |i: usize| {
                if closing {
                    l.closing_torque_nm[i]
                } else {
                    l.external_torque_nm[i]
                }
            };
            let (joint, ratio) = largest((0..DOF).map(|i| tau_ext[i].abs() / threshold(i)));
            if ratio > 1.0 {
                let mut f = FaultRecord::plain(FaultCode::ExternalTorque);
                f.joint = joint as u8 + 1;
                f.value = tau_ext[joint];
                f.limit = threshold(joint);
                self.raise(f, Some(state), events);
            }
        }
    }

    /// Under a contact fault, once braked, the arm is held compliant: a person it touched can
    /// push it away (see [`MachineLimits::contact_hold_fraction`]).
    fn hold_compliant_after_contact(&mut self) {
        if self
            .fault
            .is_some_and(|f| f.code == FaultCode::ExternalTorque)
        {
            self.law.set_compliance(self.limits.contact_hold_fraction);
        }
    }

    /// The desired state after `dt_s` more robot time; `None` when not commanding.
    fn advance(&mut self, dt_s: f64, state: &ArmState, events: &mut Events) -> Option<JointSample> {
        let sample = match self.setpoint.as_mut()? {
            Setpoint::Hold(q) => rest(*q),
            Setpoint::Plan(r) => {
                let cx = running::Context {
                    model: &self.model,
                    load: &mut self.load,
                };
                let (sample, outcome) = r.advance(dt_s, state, cx, events);
                if let Some(outcome) = outcome {
                    let request_id = r.request_id();
                    let at = sample.q;
                    let _ = events.push(Event::Finished {
                        request_id,
                        outcome,
                        at,
                    });
                    if let Some(Setpoint::Plan(r)) = self.setpoint.take() {
                        self.retire(r.motion);
                    }
                    self.setpoint = Some(Setpoint::Hold(sample.q));
                    self.set_mode(ControllerMode::Holding, events);
                }
                sample
            }
            Setpoint::Stop { profile, t_s } => {
                *t_s += dt_s;
                let sample = profile.sample(*t_s);
                if *t_s >= profile.duration_s() {
                    let at = profile.rest();
                    match self.queued.take() {
                        // At rest where the next motion starts: it goes on at once.
                        Some(next) if self.fault.is_none() => {
                            if let Some(stop_s) = self.stopping_s.take() {
                                let settled = true;
                                let _ = events.push(Event::Stopped {
                                    stop_s,
                                    at,
                                    settled,
                                });
                            }
                            let request_id = next.request_id;
                            self.setpoint = Some(Setpoint::Plan(Running::new(next)));
                            let _ = events.push(Event::Started { request_id });
                            self.set_mode(ControllerMode::Moving, events);
                        }
                        _ => {
                            self.setpoint = Some(Setpoint::Hold(at));
                            self.hold_compliant_after_contact();
                            if self.fault.is_none() {
                                self.set_mode(self.held_mode(), events);
                            }
                        }
                    }
                }
                sample
            }
        };
        Some(sample)
    }
}

#[cfg(test)]
mod tests;
