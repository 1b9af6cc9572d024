//! A fake Panda that behaves like the real one at its 1 kHz interface (REFERENCE.md section 5):
//! it is the clock, publishes a state every cycle, applies the command that answers the previous
//! state, and reuses the last torques when that command is missing.
//!
//! Its reflexes are the robot's: a joint at its position limit, a velocity beyond its limit, a
//! commanded torque beyond the torque limit, a torque step beyond 1000 Nm/s, an external force
//! beyond [`COLLISION_FORCE_N`] (the hand pushed into the table), and more than 20 consecutive
//! lost commands each raise their flag, brake the arm, and stay latched until an explicit
//! [`FakeArm::recover`] (libfranka's automatic error recovery). It enforces the hardware limits
//! of [`robot_model::PANDA`], never a configured value. Its sequence number and
//! clock start from 0 with the arm and never go back.
//!
//! The physics is an [`ArmEngine`]: rapier3d by default; the gripper is a [`FrankaHand`].

use crate::arm_engine::ArmEngine;
use crate::hand::{FingerDrive, FrankaHand};
use crate::model_arm::{GraspableObject, ModelArm};
use crate::rapier_arm::{RapierArm, RapierArmError};
use crate::rapier_scene::ObjectPose;
use crate::scene::Scene;
use igrasp_config::{ArmEngineKind, Config};
use robot_model::{ArmDynamics, ModelError, PANDA, friction};
use shm_types::{ArmState, GripperCommand, N_JOINTS, TorqueCommand, error_flags};

/// External force on the arm beyond which the collision reflex trips, N (the Panda's default
/// force threshold, `setCollisionBehavior` in libfranka's examples).
pub const COLLISION_FORCE_N: f64 = 20.0;

/// Fingers within this of fully open count as open (their contacts are collisions), m.
const OPEN_FINGERS_M: f64 = 0.01;

/// A joint this close to its hardware limit and moving further into it trips the position
/// reflex, rad.
pub const LIMIT_REFLEX_MARGIN_RAD: f64 = 1e-3;

/// Whether the arm is being controlled.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArmMode {
    /// Brakes on: holds position, waits for a first command.
    Idle,
    /// Applies torque commands.
    Controlled,
    /// A reflex braked the arm; nothing moves it until it is recovered.
    Braked,
}

/// Why a fake arm could not be built.
#[derive(Debug, thiserror::Error)]
pub enum FakeArmError {
    /// The controller's model did not load (model engine).
    #[error("arm model: {0}")]
    Model(#[from] ModelError),
    /// rapier3d could not build the arm.
    #[error("rapier arm: {0}")]
    Rapier(#[from] RapierArmError),
}

/// The fake arm's state machine; [`FakeArm::step`] is one 1 ms cycle, no I/O.
#[derive(Debug)]
pub struct FakeArm {
    engine: ArmEngine,
    hand: FrankaHand,
    /// Torques the controller commands, Nm.
    tau: [f64; N_JOINTS],
    /// Torques the robot adds for its configured load, Nm (see [`FakeArm::carry`]).
    carried: [f64; N_JOINTS],
    /// Link-side torques over the last cycle (applied minus friction), Nm.
    tau_link: [f64; N_JOINTS],
    seq: u64,
    mode: ArmMode,
    lost_in_a_row: u32,
    /// A motion started and its first command has not arrived: the cycles until it does
    /// count as lost (see [`FakeArm::start_motion`]).
    awaiting_first_command: bool,
    received: [bool; PANDA.interface.command_success_window],
    flags: u32,
    counters: ArmCounters,
    /// What tripped the last reflex (contacts, or the joint beyond its limit), for the log.
    reflex_detail: Option<String>,
    /// Commands this arm discards as if they came late (a test's starved controller).
    drops: CommandDrops,
    /// Pushes on the TCP, and the kinematics that turns them into joint torques.
    pushes: Vec<TcpPush>,
    push_chain: Option<Box<robot_model::ArmChain>>,
    /// The cycle of the first command ever applied.
    first_command_seq: Option<u64>,
}

/// Commands discarded on purpose: the last `run` cycles of every `every` (counted on the arm's
/// clock from 0), so a test can starve a controller the same way on any machine (0: none).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CommandDrops {
    /// Commands discarded in a row.
    pub run: u64,
    /// Cycles from one run of drops to the next.
    pub every: u64,
}

/// A drop pattern that drops more commands than its period has (as a command line names it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("--drop-commands {run} is more than --drop-every {every}")]
pub struct DropPatternError {
    /// Commands dropped a period.
    pub run: u64,
    /// The period, commands.
    pub every: u64,
}

impl CommandDrops {
    /// `run` commands dropped of every `every`.
    pub fn new(run: u64, every: u64) -> Result<Self, DropPatternError> {
        if run > every {
            return Err(DropPatternError { run, every });
        }
        Ok(Self { run, every })
    }

    /// Whether the command answering the state of cycle `seq` is discarded.
    pub fn drops(&self, seq: u64) -> bool {
        self.every > 0 && seq % self.every >= self.every - self.run.min(self.every)
    }
}

/// A push on the TCP from outside the arm (a person's hand): `force_n` (base frame, N) from
/// `from_cycle` cycles after the arm's first command, for `cycles` cycles. It moves the arm as a force there would (its joint
/// torques J^T f join the dynamics) and is not in the measured torques, as a hand on a Panda is
/// not: a controller sees it only as external torque. It acts while the arm is controlled; the
/// brakes of a braked or idle arm hold against it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TcpPush {
    /// The first cycle pushed, counted from the arm's first command.
    pub from_cycle: u64,
    /// Cycles pushed.
    pub cycles: u64,
    /// The force at the TCP, base frame, N.
    pub force_n: [f64; 3],
}

/// A `--push` that is not `CYCLE:CYCLES:FX,FY,FZ`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("--push {text:?}: {why} (CYCLE:CYCLES:FX,FY,FZ, N)")]
pub struct PushError {
    /// What was given.
    pub text: String,
    /// What is wrong with it.
    pub why: &'static str,
}

impl TcpPush {
    /// Parses `CYCLE:CYCLES:FX,FY,FZ` (as `--push` takes it; N), or says what is wrong.
    pub fn parse(text: &str) -> Result<Self, PushError> {
        let bad = |why: &'static str| PushError {
            text: text.to_owned(),
            why,
        };
        let [from, cycles, force] = text.split(':').collect::<Vec<_>>()[..] else {
            return Err(bad("three fields separated by ':'"));
        };
        let from_cycle = from
            .trim()
            .parse()
            .map_err(|_| bad("CYCLE is not a count"))?;
        let cycles = cycles
            .trim()
            .parse()
            .map_err(|_| bad("CYCLES is not a count"))?;
        let f: Vec<f64> = force
            .split(',')
            .map(|v| v.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| bad("a force is not a number"))?;
        let force_n: [f64; 3] = f.try_into().map_err(|_| bad("three forces"))?;
        if force_n.iter().any(|v| !v.is_finite() || v.abs() > 200.0) {
            return Err(bad("forces are finite and within 200 N"));
        }
        Ok(Self {
            from_cycle,
            cycles,
            force_n,
        })
    }

    /// Whether it acts `since` cycles after the first command.
    fn acts_at(&self, since: u64) -> bool {
        since >= self.from_cycle && since - self.from_cycle < self.cycles
    }
}

/// What the arm counted since it started.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ArmCounters {
    /// Cycles stepped.
    pub cycles: u64,
    /// Commands that answered their state in time while controlled.
    pub received: u64,
    /// Cycles, while controlled or awaiting a started motion's first command, whose command
    /// did not arrive in time.
    pub lost: u64,
    /// Reflexes raised (each braking counts once).
    pub reflexes: u64,
    /// The lowest `control_command_success_rate` published while controlled.
    pub min_success_rate_permille: u64,
    /// The first reflex since the arm started.
    pub first_reflex: Option<ReflexRecord>,
}

/// When a reflex braked the arm, and how well it was being commanded then.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReflexRecord {
    /// The arm cycle that braked.
    pub seq: u64,
    /// The reflex raised, one [`error_flags`] bit.
    pub flag: u32,
    /// Commands that arrived in time over the last 100 cycles, per mille: what tells a reflex
    /// that a starved controller's stale torques caused from one it commanded.
    pub success_rate_permille: u64,
}

impl FakeArm {
    /// An idle arm at the configured home pose, with the configured engine: rapier3d with
    /// `urdf` (text) and `scene`'s table and objects, or the controller's model of the Panda
    /// (whose table is the scene's table top; its objects do not move).
    pub fn new(config: &Config, urdf: &str, scene: &Scene) -> Result<Self, FakeArmError> {
        let q0 = config.robot.home_q_rad;
        let engine = match config.sim.arm_engine {
            ArmEngineKind::Rapier => {
                ArmEngine::Rapier(Box::new(RapierArm::new(urdf, &q0)?.with_scene(scene)))
            }
            ArmEngineKind::Model => ArmEngine::Model(Box::new(
                ModelArm::new(ArmDynamics::new(PANDA.chain()?), q0)
                    .with_objects(scene.graspable_objects())
                    .with_table(f64::from(scene.table.top_z_m)),
            )),
        };
        Ok(Self::with_engine(engine))
    }

    /// An idle arm at the configured home pose on the model engine, with `objects` and no
    /// table: deterministic and allocation-free, for in-process tests of the control thread.
    pub fn model(config: &Config, objects: Vec<GraspableObject>) -> Result<Self, FakeArmError> {
        let arm = ModelArm::new(ArmDynamics::new(PANDA.chain()?), config.robot.home_q_rad);
        Ok(Self::with_engine(ArmEngine::Model(Box::new(
            arm.with_objects(objects),
        ))))
    }

    /// An idle arm on `engine`, where the engine's arm is.
    pub fn with_engine(engine: ArmEngine) -> Self {
        let width = engine.finger_width_m();
        Self {
            engine,
            hand: FrankaHand::new(width),
            tau: [0.0; N_JOINTS],
            carried: [0.0; N_JOINTS],
            tau_link: [0.0; N_JOINTS],
            seq: 0,
            mode: ArmMode::Idle,
            lost_in_a_row: 0,
            awaiting_first_command: false,
            received: [true; PANDA.interface.command_success_window],
            flags: 0,
            counters: ArmCounters {
                min_success_rate_permille: 1000,
                ..Default::default()
            },
            reflex_detail: None,
            drops: CommandDrops::default(),
            pushes: Vec::new(),
            push_chain: None,
            first_command_seq: None,
        }
    }

    /// Pushes the TCP as `pushes` say (see [`TcpPush`]).
    pub fn with_pushes(mut self, pushes: Vec<TcpPush>) -> Result<Self, FakeArmError> {
        if !pushes.is_empty() {
            self.push_chain = Some(Box::new(PANDA.chain()?));
        }
        self.pushes = pushes;
        Ok(self)
    }

    /// The joint torques of the pushes acting this cycle, Nm.
    fn push_torques(&self) -> [f64; N_JOINTS] {
        let mut tau = [0.0; N_JOINTS];
        let (Some(chain), Some(first)) = (&self.push_chain, self.first_command_seq) else {
            return tau;
        };
        let since = self.seq - first;
        for p in self.pushes.iter().filter(|p| p.acts_at(since)) {
            let jac = chain.jacobian(&chain.forward(&self.engine.q()));
            let f = nalgebra::Vector3::from(p.force_n);
            for (i, t) in tau.iter_mut().enumerate() {
                *t += jac.fixed_view::<3, 1>(0, i).dot(&f);
            }
        }
        tau
    }

    /// Discards commands as `drops` says from now on (the last torques stay applied).
    pub fn with_drops(mut self, drops: CommandDrops) -> Self {
        self.drops = drops;
        self
    }

    /// What the arm counted so far.
    pub fn counters(&self) -> ArmCounters {
        self.counters
    }

    /// The current mode.
    pub fn mode(&self) -> ArmMode {
        self.mode
    }

    /// The engine.
    pub fn engine(&self) -> &ArmEngine {
        &self.engine
    }

    /// The hand.
    pub fn hand(&self) -> &FrankaHand {
        &self.hand
    }

    /// The latched reflexes, [`error_flags`] bits.
    pub fn flags(&self) -> u32 {
        self.flags
    }

    /// What tripped the last reflex since the last recovery, if it is known: the contacts of a
    /// collision ("panda_hand on object 7: 35.7 N; ..."), or the joint beyond its limit
    /// ("joint 7 at 2.704 rad/s, limit 2.61").
    pub fn reflex_detail(&self) -> Option<&str> {
        self.reflex_detail.as_deref()
    }

    /// The scene objects' poses now (none on the model engine).
    pub fn object_poses(&self, out: &mut Vec<ObjectPose>) {
        self.engine.object_poses(out);
    }

    /// Clears the latched reflexes; the arm waits, braked, for its next command.
    pub fn recover(&mut self) {
        self.flags = 0;
        self.reflex_detail = None;
        self.lost_in_a_row = 0;
        if self.mode == ArmMode::Braked {
            self.mode = ArmMode::Idle;
        }
    }

    /// Torques (Nm) the robot adds to the controller's while it controls: the gravity of the
    /// load it was told of (what a Panda does after `set_load`). Zero by default.
    pub fn carry(&mut self, tau_nm: [f64; N_JOINTS]) {
        self.carried = tau_nm;
    }

    /// A motion started (over FCI, the robot accepted a Move): as on a Panda, it expects a
    /// command every cycle from now on, the first one included, so a client that never
    /// commands it (it left, or hangs, after its Move) meets the communication reflex after
    /// `PANDA.interface.max_lost_commands` + 1 cycles instead of leaving the motion running for ever. Once
    /// per motion: a second call before its first command does not restart the count.
    pub fn start_motion(&mut self) {
        if self.mode == ArmMode::Idle && !self.awaiting_first_command {
            self.awaiting_first_command = true;
            self.lost_in_a_row = 0;
        }
    }

    /// The controller ended its motion: the brakes hold the arm until the next command.
    pub fn release(&mut self) {
        self.awaiting_first_command = false;
        if self.mode == ArmMode::Controlled {
            self.mode = ArmMode::Idle;
        }
    }

    /// The state to publish now (before any command for it has arrived).
    pub fn state(&self) -> ArmState {
        ArmState {
            seq: self.seq,
            robot_time_ns: self.seq * PANDA.interface.control_period_ns,
            published_ns: 0,
            q: self.engine.q(),
            dq: self.engine.dq(),
            tau_measured: self.tau_link,
            tau_commanded: self.tau,
            gripper_width_m: self.engine.finger_width_m(),
            control_command_success_rate: self.received_in_window() as f64
                / PANDA.interface.command_success_window as f64,
            error_flags: self.flags,
            grasped: u8::from(self.hand.is_grasped()),
            reserved: [0; 3],
        }
    }

    /// One cycle: takes the newest command received since the last state (if any), steps the
    /// world 1 ms, and returns the next state.
    pub fn step(&mut self, command: Option<&TorqueCommand>) -> ArmState {
        let on_time = command.filter(|c| c.state_seq == self.seq && !self.drops.drops(self.seq));
        match (self.mode, on_time) {
            (ArmMode::Idle, None) if self.awaiting_first_command => self.miss(),
            (ArmMode::Braked, _) | (ArmMode::Idle, None) => {}
            (ArmMode::Idle, Some(c)) => {
                self.mode = ArmMode::Controlled;
                self.awaiting_first_command = false;
                self.apply(c);
            }
            (ArmMode::Controlled, Some(c)) => self.apply(c),
            (ArmMode::Controlled, None) => self.lose(),
        }
        let dt_s = PANDA.interface.control_period_ns as f64 * 1e-9;
        self.hand.step(&mut self.engine, dt_s);
        if self.mode == ArmMode::Controlled {
            let f = friction::torques(&self.engine.dq());
            let applied: [f64; N_JOINTS] = core::array::from_fn(|i| self.tau[i] + self.carried[i]);
            self.tau_link = core::array::from_fn(|i| applied[i] - f[i]);
            let push = self.push_torques();
            let moving: [f64; N_JOINTS] = core::array::from_fn(|i| applied[i] + push[i]);
            if !self.engine.step(&moving, dt_s) {
                self.brake(error_flags::JOINT_VELOCITY_LIMIT);
            }
            self.check_reflexes();
        } else {
            self.engine.step_braked();
            self.tau_link = [0.0; N_JOINTS];
        }
        self.seq += 1;
        self.counters.cycles += 1;
        let state = self.state();
        if self.mode == ArmMode::Controlled {
            let permille = self.success_rate_permille();
            let c = &mut self.counters;
            c.min_success_rate_permille = c.min_success_rate_permille.min(permille);
        }
        state
    }

    /// Starts a gripper command (the Franka Hand's move, grasp, stop or homing).
    pub fn command_gripper(&mut self, command: &GripperCommand) {
        self.hand.command(command, self.engine.finger_width_m());
    }

    fn brake(&mut self, flag: u32) {
        if self.mode != ArmMode::Braked {
            self.counters.reflexes += 1;
            let success_rate_permille = self.success_rate_permille();
            self.counters.first_reflex.get_or_insert(ReflexRecord {
                seq: self.seq,
                flag,
                success_rate_permille,
            });
        }
        self.flags |= flag;
        self.mode = ArmMode::Braked;
        self.awaiting_first_command = false;
        self.engine.halt();
        self.tau = [0.0; N_JOINTS];
        self.tau_link = [0.0; N_JOINTS];
    }

    fn apply(&mut self, command: &TorqueCommand) {
        self.first_command_seq.get_or_insert(self.seq);
        self.counters.received += 1;
        self.lost_in_a_row = 0;
        self.record(true);
        let max_step =
            PANDA.limits.torque_rate_max_nm_per_s * PANDA.interface.control_period_ns as f64 * 1e-9;
        for i in 0..N_JOINTS {
            let tau = command.tau[i];
            if !tau.is_finite() || tau.abs() > PANDA.limits.tau_max_nm[i] + 1e-9 {
                return self.brake(error_flags::TORQUE_LIMIT);
            }
            if (tau - self.tau[i]).abs() > max_step + 1e-9 {
                return self.brake(error_flags::TORQUE_RATE_LIMIT);
            }
        }
        self.tau = command.tau;
    }

    /// A missing command: the last torques stay applied, as on the real robot.
    fn lose(&mut self) {
        self.record(false);
        self.miss();
    }

    /// A command that did not come, counted towards the communication reflex. Before a
    /// motion's first command it is not in the success rate, which rates the commands of a
    /// motion under way.
    fn miss(&mut self) {
        self.counters.lost += 1;
        self.lost_in_a_row += 1;
        if self.lost_in_a_row > PANDA.interface.max_lost_commands {
            self.brake(error_flags::COMMUNICATION_CONSTRAINTS);
        }
    }

    /// Commands of the last `PANDA.interface.command_success_window` cycles that arrived in time.
    fn received_in_window(&self) -> usize {
        self.received.iter().filter(|r| **r).count()
    }

    /// The published `control_command_success_rate`, per mille.
    fn success_rate_permille(&self) -> u64 {
        (self.received_in_window() * 1000 / PANDA.interface.command_success_window) as u64
    }

    fn record(&mut self, received: bool) {
        self.received[(self.seq as usize) % PANDA.interface.command_success_window] = received;
    }

    fn check_reflexes(&mut self) {
        // Open fingers pushed by an object are a collision (landing on it, sweeping it); fingers
        // that have closed on one feel its reaction, which is not.
        let open = self.engine.finger_width_m() >= PANDA.hand.max_width_m - OPEN_FINGERS_M;
        let fingers = open && !self.hand.is_closing_on_something();
        let force = self.engine.collision_force_n(fingers);
        if force > COLLISION_FORCE_N {
            self.reflex_detail = Some(match &self.engine {
                ArmEngine::Rapier(a) => a.describe_contacts(),
                ArmEngine::Model(_) => format!("the TCP pushed into the table: {force:.1} N"),
            });
            return self.brake(error_flags::COLLISION);
        }
        let (q, dq) = (self.engine.q(), self.engine.dq());
        for i in 0..N_JOINTS {
            let (min, max) = (
                PANDA.limits.q_min_rad[i] + LIMIT_REFLEX_MARGIN_RAD,
                PANDA.limits.q_max_rad[i] - LIMIT_REFLEX_MARGIN_RAD,
            );
            // At the limit and pushing further in: a recovered arm can still move back out.
            if (q[i] < min && dq[i] <= 0.0) || (q[i] > max && dq[i] >= 0.0) {
                self.reflex_detail = Some(format!(
                    "joint {} at {:.4} rad, limits [{}, {}]",
                    i + 1,
                    q[i],
                    PANDA.limits.q_min_rad[i],
                    PANDA.limits.q_max_rad[i]
                ));
                self.engine
                    .clamp_q(&PANDA.limits.q_min_rad, &PANDA.limits.q_max_rad);
                return self.brake(error_flags::JOINT_POSITION_LIMIT);
            }
            if dq[i].abs() > PANDA.limits.dq_max_rad_per_s[i] {
                self.reflex_detail = Some(format!(
                    "joint {} at {:.3} rad/s, limit {}",
                    i + 1,
                    dq[i],
                    PANDA.limits.dq_max_rad_per_s[i]
                ));
                return self.brake(error_flags::JOINT_VELOCITY_LIMIT);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use robot_model::PANDA;

    /// Both engines, at home, with the default scene's table and objects.
    fn arms() -> [FakeArm; 2] {
        let mut config = Config::defaults().unwrap();
        let scene = Scene::default_scene().unwrap();
        let rapier = FakeArm::new(&config, PANDA.urdf, &scene).unwrap();
        config.sim.arm_engine = ArmEngineKind::Model;
        let model = FakeArm::new(&config, PANDA.urdf, &scene).unwrap();
        assert_eq!(
            (rapier.engine().name(), model.engine().name()),
            ("rapier", "model")
        );
        [rapier, model]
    }

    fn arm() -> FakeArm {
        let [rapier, _] = arms();
        rapier
    }

    fn answer(state: &ArmState, tau: [f64; N_JOINTS]) -> TorqueCommand {
        TorqueCommand {
            state_seq: state.seq,
            published_ns: 0,
            tau,
        }
    }

    #[test]
    fn idle_until_first_command_then_applies_it() {
        let mut a = arm();
        let s0 = a.state();
        let s1 = a.step(None);
        assert_eq!((s1.seq, a.mode(), s1.q), (1, ArmMode::Idle, s0.q));
        let s2 = a.step(Some(&answer(&s1, [1.0; N_JOINTS])));
        assert_eq!(a.mode(), ArmMode::Controlled);
        assert_eq!(s2.tau_commanded, [1.0; N_JOINTS]);
        assert!(s2.dq[0] > 0.0);
    }

    #[test]
    fn too_many_lost_commands_brake_the_arm_until_recovered() {
        let mut a = arm();
        let s = a.step(None);
        let first = answer(&s, [0.0; N_JOINTS]);
        a.step(Some(&first));
        for _ in 0..20 {
            a.step(Some(&first)); // answers an old state: lost
            assert_eq!(a.mode(), ArmMode::Controlled);
        }
        let s = a.step(None);
        assert_eq!(a.mode(), ArmMode::Braked);
        assert_ne!(s.error_flags & error_flags::COMMUNICATION_CONSTRAINTS, 0);
        assert!(
            (s.control_command_success_rate - 0.79).abs() < 1e-12,
            "{}",
            s.control_command_success_rate
        );
        // Latched: good commands do not clear it.
        for _ in 0..5 {
            let s = a.state();
            let s = a.step(Some(&answer(&s, [0.0; N_JOINTS])));
            assert_ne!(s.error_flags, 0);
            assert_eq!(a.mode(), ArmMode::Braked);
        }
        assert_eq!(
            a.counters().first_reflex,
            Some(ReflexRecord {
                seq: 22,
                flag: error_flags::COMMUNICATION_CONSTRAINTS,
                success_rate_permille: 790
            })
        );
        a.recover();
        let s = a.step(None);
        assert_eq!((s.error_flags, a.mode()), (0, ArmMode::Idle));
        a.step(Some(&answer(&s, [0.0; N_JOINTS])));
        assert_eq!(a.mode(), ArmMode::Controlled);
    }

    #[test]
    fn a_started_motion_that_is_never_commanded_meets_the_communication_reflex() {
        let mut a = arm();
        a.step(None);
        a.start_motion();
        for i in 0..PANDA.interface.max_lost_commands {
            a.step(None);
            assert_eq!(a.mode(), ArmMode::Idle);
            if i == 10 {
                a.start_motion(); // the same motion: its count goes on
            }
        }
        let s = a.step(None);
        assert_eq!(a.mode(), ArmMode::Braked);
        assert_eq!(s.error_flags, error_flags::COMMUNICATION_CONSTRAINTS);
        assert_eq!(
            a.counters().lost,
            u64::from(PANDA.interface.max_lost_commands) + 1
        );
        assert_eq!(
            s.control_command_success_rate, 1.0,
            "no motion under way to rate"
        );

        // A first command within the limit takes control; one released motion does not make
        // the next idle arm wait for commands.
        a.recover();
        a.step(None);
        a.start_motion();
        for _ in 0..PANDA.interface.max_lost_commands {
            a.step(None);
        }
        let s = a.state();
        a.step(Some(&answer(&s, [0.0; N_JOINTS])));
        assert_eq!(a.mode(), ArmMode::Controlled);
        a.release();
        for _ in 0..2 * PANDA.interface.max_lost_commands {
            a.step(None);
        }
        assert_eq!((a.mode(), a.flags()), (ArmMode::Idle, 0));
    }

    #[test]
    fn dropped_commands_are_the_last_run_of_every_period() {
        let d = CommandDrops { run: 2, every: 5 };
        let dropped: Vec<u64> = (0..12).filter(|s| d.drops(*s)).collect();
        assert_eq!(dropped, [3, 4, 8, 9]);
        assert!((0..10).all(|s| CommandDrops { run: 9, every: 3 }.drops(s)));
        assert!((0..10).all(|s| !CommandDrops::default().drops(s)));
        assert_eq!(CommandDrops::new(2, 5), Ok(d));
        assert_eq!(
            CommandDrops::new(5, 3).map_err(|e| e.to_string()),
            Err("--drop-commands 5 is more than --drop-every 3".into())
        );
    }

    #[test]
    fn a_dropped_command_is_lost_and_the_last_torques_stay_applied() {
        for mut a in arms() {
            a = a.with_drops(CommandDrops { run: 1, every: 4 });
            let mut s = a.step(None);
            let mut applied = Vec::new();
            for k in 0..8 {
                s = a.step(Some(&answer(&s, [0.01 * (k + 1) as f64; N_JOINTS])));
                applied.push(s.tau_commanded[0]);
            }
            // States 1..=8 were answered; the answer to state 3 and to state 7 was dropped.
            let want = [0.01, 0.02, 0.02, 0.04, 0.05, 0.06, 0.06, 0.08];
            assert!(
                applied.iter().zip(want).all(|(a, w)| (a - w).abs() < 1e-12),
                "{applied:?}"
            );
            assert_eq!((a.counters().received, a.counters().lost), (6, 2));
            assert_eq!(a.mode(), ArmMode::Controlled);
        }
    }

    #[test]
    fn a_torque_step_beyond_the_rate_limit_is_a_reflex() {
        let mut a = arm();
        let s = a.step(None);
        let s = a.step(Some(&answer(&s, [0.5; N_JOINTS])));
        assert_eq!(s.error_flags, 0);
        let s = a.step(Some(&answer(&s, [2.0; N_JOINTS])));
        assert_eq!(s.error_flags, error_flags::TORQUE_RATE_LIMIT);
        assert_eq!((a.mode(), s.dq), (ArmMode::Braked, [0.0; N_JOINTS]));
    }

    #[test]
    fn joint_limits_brake_the_arm_and_raise_the_flag() {
        for mut a in arms() {
            joint_limit_reflex(&mut a);
        }
    }

    fn joint_limit_reflex(a: &mut FakeArm) {
        let mut s = a.step(None);
        let mut tau = [0.0f64; N_JOINTS];
        for _ in 0..3000 {
            tau[3] = (tau[3] + 1.0).min(87.0);
            s = a.step(Some(&answer(&s, tau)));
            if s.error_flags != 0 {
                break;
            }
        }
        assert_ne!(
            s.error_flags & (error_flags::JOINT_POSITION_LIMIT | error_flags::JOINT_VELOCITY_LIMIT),
            0
        );
        assert_eq!(a.mode(), ArmMode::Braked);
        assert!(s.q[3] <= PANDA.limits.q_max_rad[3] + 1e-12);
    }

    #[test]
    fn a_push_on_the_tcp_moves_the_arm_but_is_not_in_its_measured_torques() {
        let config = Config::defaults().unwrap();
        let push = TcpPush::parse("10:200:0,20,0").unwrap();
        assert_eq!(
            push,
            TcpPush {
                from_cycle: 10,
                cycles: 200,
                force_n: [0.0, 20.0, 0.0]
            }
        );
        for bad in ["10:200", "a:1:0,0,0", "1:1:0,0", "1:1:0,0,1e9"] {
            assert!(TcpPush::parse(bad).is_err(), "{bad}");
        }
        let mut pushed = FakeArm::model(&config, vec![])
            .unwrap()
            .with_pushes(vec![push])
            .unwrap();
        let mut still = FakeArm::model(&config, vec![]).unwrap();
        let (mut a, mut b) = (pushed.step(None), still.step(None));
        for _ in 0..300 {
            // Both commanded nothing but zero torques (the model's arm weighs nothing).
            a = pushed.step(Some(&answer(&a, [0.0; N_JOINTS])));
            b = still.step(Some(&answer(&b, [0.0; N_JOINTS])));
        }
        let tcp_y = |s: &ArmState| {
            PANDA
                .chain()
                .unwrap()
                .forward(&s.q)
                .tcp
                .translation
                .vector
                .y
        };
        assert!(tcp_y(&a) - tcp_y(&b) > 1e-3, "pushed along +y");
        assert_eq!(b.q, config.robot.home_q_rad, "the other arm stays");
        // Joint 1 bears the push (its lever is the TCP's reach) but measures only friction.
        let chain = PANDA.chain().unwrap();
        let jac = chain.jacobian(&chain.forward(&a.q));
        let push_nm = jac[(1, 0)] * 20.0;
        assert!(push_nm.abs() > 3.0, "{push_nm}");
        assert!(
            a.tau_measured[0].abs() < 0.2 * push_nm.abs(),
            "measured {} Nm of a {push_nm} Nm push",
            a.tau_measured[0]
        );
    }

    #[test]
    fn a_tcp_pushed_into_the_table_is_a_collision_reflex() {
        let home = Config::defaults().unwrap().robot.home_q_rad;
        let tcp_z = PANDA
            .chain()
            .unwrap()
            .forward(&home)
            .tcp
            .translation
            .vector
            .z;
        // A table 2 cm below the TCP at home, in each engine.
        let table = tcp_z - 0.02;
        let rapier =
            RapierArm::new(PANDA.urdf, &home)
                .unwrap()
                .with_table(table, [0.2, -0.6], [0.9, 0.6]);
        let model = ModelArm::new(ArmDynamics::new(PANDA.chain().unwrap()), home).with_table(table);
        for engine in [
            ArmEngine::Rapier(Box::new(rapier)),
            ArmEngine::Model(Box::new(model)),
        ] {
            let mut a = FakeArm::with_engine(engine);
            pushed_into_the_table(&mut a, home);
        }
    }

    /// A slow joint-space pull of the shoulder forward and down into the table (rate-limited,
    /// damped: no other reflex on the way).
    fn pushed_into_the_table(a: &mut FakeArm, home: [f64; N_JOINTS]) {
        let mut s = a.step(None);
        let mut target = home;
        target[1] += 0.5;
        for _ in 0..5000 {
            let tau: [f64; N_JOINTS] = core::array::from_fn(|i| {
                let want = (600.0 * (target[i] - s.q[i]) - 50.0 * s.dq[i]).clamp(-30.0, 30.0);
                s.tau_commanded[i] + (want - s.tau_commanded[i]).clamp(-1.0, 1.0)
            });
            s = a.step(Some(&answer(&s, tau)));
            if s.error_flags != 0 {
                break;
            }
        }
        assert_eq!(s.error_flags, error_flags::COLLISION, "{:?}", a.engine());
        assert_eq!(a.mode(), ArmMode::Braked);
        // The reflex says what touched what, and a recovery forgets it.
        let detail = a.reflex_detail().expect("a collision's detail").to_owned();
        assert!(detail.contains("table"), "{detail}");
        a.recover();
        assert_eq!(a.reflex_detail(), None);
    }

    #[test]
    fn a_joint_past_its_velocity_limit_brakes_the_arm_and_names_the_joint() {
        // The wrist spun up by a torque ramped at 0.5 Nm a cycle (within the rate limit) to 5 Nm.
        let mut a = FakeArm::model(&Config::defaults().unwrap(), vec![]).unwrap();
        let mut s = a.step(None);
        for _ in 0..2000 {
            let mut tau = [0.0; N_JOINTS];
            tau[6] = (s.tau_commanded[6] + 0.5).min(5.0);
            s = a.step(Some(&answer(&s, tau)));
            if s.error_flags != 0 {
                break;
            }
        }
        assert_eq!(s.error_flags, error_flags::JOINT_VELOCITY_LIMIT);
        assert_eq!(a.mode(), ArmMode::Braked);
        let detail = a.reflex_detail().expect("the joint's detail");
        let limit = PANDA.limits.dq_max_rad_per_s[6];
        assert!(detail.starts_with("joint 7 at "), "{detail}");
        assert!(
            detail.ends_with(&format!("rad/s, limit {limit}")),
            "{detail}"
        );
        let first = a
            .counters()
            .first_reflex
            .expect("the first reflex's record");
        assert_eq!(first.flag, error_flags::JOINT_VELOCITY_LIMIT);
    }

    #[test]
    fn a_carried_load_adds_to_the_motion_but_not_to_the_commanded_torque() {
        let mut a = FakeArm::model(&Config::defaults().unwrap(), vec![]).unwrap();
        let model = ArmDynamics::new(PANDA.chain().unwrap());
        let tau = [0.8, -0.5, 0.3, 0.9, 0.2, -0.4, 0.1];
        let carried = [0.0, 1.5, 0.0, -0.7, 0.0, 0.2, 0.0];
        a.carry(carried);
        let s0 = a.step(None);
        let s1 = a.step(Some(&answer(&s0, tau)));
        let s2 = a.step(Some(&answer(&s1, tau)));
        // The arm moves under both; the robot reports what the client asked for as desired.
        let ddq: [f64; N_JOINTS] = core::array::from_fn(|i| (s2.dq[i] - s1.dq[i]) / 1e-3);
        let expected = model.rnea(&s1.q, &s1.dq, &ddq, false);
        for i in 0..N_JOINTS {
            assert!((s2.tau_measured[i] - expected[i]).abs() < 1e-6, "joint {i}");
            assert!(
                (expected[i] - tau[i] - carried[i]).abs() < 0.05,
                "joint {i}: {expected:?}"
            );
        }
        assert_eq!(s2.tau_commanded, tau);
    }

    #[test]
    fn the_link_torque_is_what_the_motion_needs_in_the_model_engine() {
        let mut a = FakeArm::model(&Config::defaults().unwrap(), vec![]).unwrap();
        let model = ArmDynamics::new(PANDA.chain().unwrap());
        let s0 = a.step(None);
        let s1 = a.step(Some(&answer(&s0, [0.8, -0.5, 0.3, 0.9, 0.2, -0.4, 0.1])));
        let s2 = a.step(Some(&answer(&s1, [0.8, -0.5, 0.3, 0.9, 0.2, -0.4, 0.1])));
        let ddq: [f64; N_JOINTS] = core::array::from_fn(|i| (s2.dq[i] - s1.dq[i]) / 1e-3);
        let expected = model.rnea(&s1.q, &s1.dq, &ddq, false);
        for i in 0..N_JOINTS {
            assert!((s2.tau_measured[i] - expected[i]).abs() < 1e-6, "joint {i}");
        }
    }

    #[test]
    fn a_grasp_closes_on_the_object_under_the_tcp_or_on_nothing() {
        let config = Config::defaults().unwrap();
        let tcp = PANDA.chain().unwrap().forward(&config.robot.home_q_rad).tcp;
        let t = tcp.translation.vector;
        // At home the fingers close along base y: a box 6 cm deep in y, then the same box turned
        // a quarter, then a cylinder 5 cm across.
        let object = GraspableObject {
            centre_in_base_m: [t.x, t.y, t.z],
            size_m: [0.05, 0.06, 0.1],
            yaw_rad: 0.0,
            round: false,
        };
        let turned = GraspableObject {
            yaw_rad: std::f64::consts::FRAC_PI_2,
            ..object
        };
        let can = GraspableObject {
            size_m: [0.05, 0.05, 0.1],
            yaw_rad: 0.7,
            round: true,
            ..object
        };
        for (objects, width, grasped) in [
            (vec![object], 0.06, 1),
            (vec![turned], 0.05, 1),
            (vec![can], 0.05, 1),
            (vec![], 0.0, 0),
        ] {
            let mut a = FakeArm::model(&config, objects).unwrap();
            a.command_gripper(&GripperCommand {
                action: shm_types::GripperAction::Grasp as u8,
                width_m: 0.05,
                epsilon_outer_m: 0.015,
                ..Default::default()
            });
            let mut s = a.state();
            for _ in 0..1000 {
                s = a.step(None);
            }
            assert!(
                (s.gripper_width_m - width).abs() < 1e-9,
                "{}",
                s.gripper_width_m
            );
            assert_eq!(s.grasped, grasped);
        }
    }
}
