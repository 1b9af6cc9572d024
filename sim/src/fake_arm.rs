//! A fake Panda that behaves like the real one at its 1 kHz interface (REFERENCE.md section 5):
//! it is the clock, publishes a state every cycle, applies the command that answers the previous
//! state, and reuses the last torques when that command is missing.
//!
//! Its reflexes are the robot's: a joint beyond its position limit, a velocity beyond its limit,
//! a commanded torque beyond the torque limit, a torque step beyond 1000 Nm/s, and more than 20
//! consecutive lost commands each raise their flag, brake the arm, and stay latched until an
//! explicit [`FakeArm::recover`] (libfranka's automatic error recovery). It enforces the
//! hardware limits of [`igrasp_config::hardware::PANDA`], never a configured value. Its
//! sequence number and clock start from 0 with the arm and never go back.

use crate::arm_model;
use controller::model::{ArmDynamics, ModelError, friction, panda};
use igrasp_config::Config;
use igrasp_config::hardware::{
    CONTROL_PERIOD_NS, GRIPPER_MAX_WIDTH_M, GRIPPER_SPEED_M_PER_S, MAX_LOST_COMMANDS, PANDA,
};
use shm_types::{ArmState, GripperAction, GripperCommand, N_JOINTS, TorqueCommand, error_flags};

/// Commands over which `control_command_success_rate` is averaged.
const SUCCESS_WINDOW: usize = 100;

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

/// Something the fake gripper can close on: a box or an elliptic cylinder standing on the
/// table, turned about the base z axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspableObject {
    /// Centre, base frame, m.
    pub centre_in_base_m: [f64; 3],
    /// Side lengths along the object's own axes, m.
    pub size_m: [f64; 3],
    /// Rotation of the object's x axis about the base z axis, rad.
    pub yaw_rad: f64,
    /// Round in plan (an ellipse of the size's x and y), not a box.
    pub round: bool,
}

impl GraspableObject {
    /// The object's width along the horizontal unit direction `d` (base frame), m.
    fn width_along(&self, d: [f64; 2]) -> f64 {
        let (s, c) = self.yaw_rad.sin_cos();
        // `d` in the object's frame.
        let (x, y) = (c * d[0] + s * d[1], -s * d[0] + c * d[1]);
        let [sx, sy, _] = self.size_m;
        if self.round {
            ((sx * x).powi(2) + (sy * y).powi(2)).sqrt()
        } else {
            sx * x.abs() + sy * y.abs()
        }
    }

    /// Whether `p` (base frame) is within `margin` of the object's box.
    fn holds(&self, p: [f64; 3], margin: f64) -> bool {
        let (s, c) = self.yaw_rad.sin_cos();
        let d = [
            p[0] - self.centre_in_base_m[0],
            p[1] - self.centre_in_base_m[1],
        ];
        let local = [
            c * d[0] + s * d[1],
            -s * d[0] + c * d[1],
            p[2] - self.centre_in_base_m[2],
        ];
        (0..3).all(|i| local[i].abs() <= self.size_m[i] / 2.0 + margin)
    }
}

/// How far below the table top the TCP may be pushed before the collision reflex, m.
pub const TABLE_PENETRATION_M: f64 = 0.005;

/// How far outside an object's box the TCP may be and still close on it, m.
const GRASP_CAPTURE_M: f64 = 0.01;

/// The fake arm's state machine; [`FakeArm::step`] is one 1 ms cycle, no I/O, no allocation.
#[derive(Debug, Clone)]
pub struct FakeArm {
    model: ArmDynamics,
    q: [f64; N_JOINTS],
    dq: [f64; N_JOINTS],
    /// Torques applied, Nm.
    tau: [f64; N_JOINTS],
    /// Link-side torques over the last cycle (applied minus friction), Nm.
    tau_link: [f64; N_JOINTS],
    seq: u64,
    mode: ArmMode,
    lost_in_a_row: u32,
    received: [bool; SUCCESS_WINDOW],
    flags: u32,
    /// Finger distance, m, and where it is going, m.
    gripper_width_m: f64,
    gripper_goal_m: f64,
    /// Width of the object the fingers are closing on, if any, m.
    closing_on: Option<f64>,
    objects: Vec<GraspableObject>,
    /// Height of the table top, base frame, m: a TCP pushed below it is a collision.
    table_top_z_m: Option<f64>,
}

impl FakeArm {
    /// An idle arm at the configured home pose with the project's Panda model.
    pub fn new(config: &Config) -> Result<Self, ModelError> {
        Ok(Self::with_model(config, ArmDynamics::new(panda()?)))
    }

    /// An idle arm at the home pose with `model`'s dynamics.
    pub fn with_model(config: &Config, model: ArmDynamics) -> Self {
        Self {
            model,
            q: config.robot.home_q_rad,
            dq: [0.0; N_JOINTS],
            tau: [0.0; N_JOINTS],
            tau_link: [0.0; N_JOINTS],
            seq: 0,
            mode: ArmMode::Idle,
            lost_in_a_row: 0,
            received: [true; SUCCESS_WINDOW],
            flags: 0,
            gripper_width_m: GRIPPER_MAX_WIDTH_M,
            gripper_goal_m: GRIPPER_MAX_WIDTH_M,
            closing_on: None,
            objects: Vec::new(),
            table_top_z_m: None,
        }
    }

    /// A table at `z_m` (base frame, m): pushing the TCP more than [`TABLE_PENETRATION_M`] below
    /// it raises the collision reflex, as the real robot's external-force reflex would.
    pub fn with_table(mut self, z_m: f64) -> Self {
        self.table_top_z_m = Some(z_m);
        self
    }

    /// The objects the gripper can close on.
    pub fn with_objects(mut self, objects: Vec<GraspableObject>) -> Self {
        self.objects = objects;
        self
    }

    /// The current mode.
    pub fn mode(&self) -> ArmMode {
        self.mode
    }

    /// The latched reflexes, [`error_flags`] bits.
    pub fn flags(&self) -> u32 {
        self.flags
    }

    /// Clears the latched reflexes; the arm waits, braked, for its next command.
    pub fn recover(&mut self) {
        self.flags = 0;
        self.lost_in_a_row = 0;
        if self.mode == ArmMode::Braked {
            self.mode = ArmMode::Idle;
        }
    }

    /// The state to publish now (before any command for it has arrived).
    pub fn state(&self) -> ArmState {
        let ok = self.received.iter().filter(|r| **r).count();
        ArmState {
            seq: self.seq,
            robot_time_ns: self.seq * CONTROL_PERIOD_NS,
            published_ns: 0,
            q: self.q,
            dq: self.dq,
            tau_measured: self.tau_link,
            tau_commanded: self.tau,
            gripper_width_m: self.gripper_width_m,
            control_command_success_rate: ok as f64 / SUCCESS_WINDOW as f64,
            error_flags: self.flags,
            grasped: u8::from(
                self.closing_on.is_some()
                    && (self.gripper_width_m - self.gripper_goal_m).abs() < 1e-9,
            ),
            reserved: [0; 3],
        }
    }

    /// One cycle: takes the newest command received since the last state (if any), integrates
    /// 1 ms, and returns the next state.
    pub fn step(&mut self, command: Option<&TorqueCommand>) -> ArmState {
        let on_time = command.filter(|c| c.state_seq == self.seq);
        match (self.mode, on_time) {
            (ArmMode::Braked, _) | (ArmMode::Idle, None) => {}
            (ArmMode::Idle, Some(c)) => {
                self.mode = ArmMode::Controlled;
                self.apply(c);
            }
            (ArmMode::Controlled, Some(c)) => self.apply(c),
            (ArmMode::Controlled, None) => self.lose(),
        }
        let dt_s = CONTROL_PERIOD_NS as f64 * 1e-9;
        if self.mode == ArmMode::Controlled {
            let f = friction::torques(&self.dq);
            self.tau_link = core::array::from_fn(|i| self.tau[i] - f[i]);
            if !arm_model::step(&self.model, &mut self.q, &mut self.dq, &self.tau, dt_s) {
                self.brake(error_flags::JOINT_VELOCITY_LIMIT);
            }
            self.check_motion_limits();
        } else {
            self.dq = [0.0; N_JOINTS];
            self.tau_link = [0.0; N_JOINTS];
        }
        let step = GRIPPER_SPEED_M_PER_S * dt_s;
        self.gripper_width_m += (self.gripper_goal_m - self.gripper_width_m).clamp(-step, step);
        self.seq += 1;
        self.state()
    }

    /// Commands the fingers. A grasp closes until the fingers meet the object between them (an
    /// object whose box holds the TCP) or, with nothing there, until they close completely.
    pub fn command_gripper(&mut self, command: &GripperCommand) {
        match command.action() {
            Ok(GripperAction::Grasp) => {
                let object = self.object_at_tcp();
                self.closing_on = object;
                self.gripper_goal_m = object.unwrap_or(0.0);
            }
            Ok(GripperAction::Move) => {
                self.closing_on = None;
                self.gripper_goal_m = command.width_m.clamp(0.0, GRIPPER_MAX_WIDTH_M);
            }
            Ok(GripperAction::Homing) => {
                self.closing_on = None;
                self.gripper_goal_m = GRIPPER_MAX_WIDTH_M;
            }
            Ok(GripperAction::Stop) => self.gripper_goal_m = self.gripper_width_m,
            Err(_) => {}
        }
    }

    /// Width across the fingers (along the TCP's y axis) of the object between them, if any, m.
    fn object_at_tcp(&self) -> Option<f64> {
        let tcp = self.model.chain().forward(&self.q).tcp;
        let t = tcp.translation.vector;
        let y = tcp.rotation * nalgebra::Vector3::y();
        let across = nalgebra::Vector2::new(y.x, y.y);
        let across = if across.norm() > 1e-6 {
            across.normalize()
        } else {
            nalgebra::Vector2::x()
        };
        self.objects
            .iter()
            .find(|o| o.holds([t.x, t.y, t.z], GRASP_CAPTURE_M))
            .map(|o| o.width_along([across.x, across.y]).min(GRIPPER_MAX_WIDTH_M))
    }

    fn brake(&mut self, flag: u32) {
        self.flags |= flag;
        self.mode = ArmMode::Braked;
        self.dq = [0.0; N_JOINTS];
        self.tau = [0.0; N_JOINTS];
        self.tau_link = [0.0; N_JOINTS];
    }

    fn apply(&mut self, command: &TorqueCommand) {
        self.lost_in_a_row = 0;
        self.record(true);
        let max_step = PANDA.torque_rate_max_nm_per_s * CONTROL_PERIOD_NS as f64 * 1e-9;
        for i in 0..N_JOINTS {
            let tau = command.tau[i];
            if !tau.is_finite() || tau.abs() > PANDA.tau_max_nm[i] + 1e-9 {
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
        self.lost_in_a_row += 1;
        self.record(false);
        if self.lost_in_a_row > MAX_LOST_COMMANDS {
            self.brake(error_flags::COMMUNICATION_CONSTRAINTS);
        }
    }

    fn record(&mut self, received: bool) {
        self.received[(self.seq as usize) % SUCCESS_WINDOW] = received;
    }

    fn check_motion_limits(&mut self) {
        if let Some(table) = self.table_top_z_m {
            let tcp = self.model.chain().forward(&self.q).tcp.translation.vector;
            if tcp.z < table - TABLE_PENETRATION_M {
                return self.brake(error_flags::COLLISION);
            }
        }
        for i in 0..N_JOINTS {
            if self.q[i] < PANDA.q_min_rad[i] || self.q[i] > PANDA.q_max_rad[i] {
                self.q[i] = self.q[i].clamp(PANDA.q_min_rad[i], PANDA.q_max_rad[i]);
                return self.brake(error_flags::JOINT_POSITION_LIMIT);
            }
            if self.dq[i].abs() > PANDA.dq_max_rad_per_s[i] {
                return self.brake(error_flags::JOINT_VELOCITY_LIMIT);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arm() -> FakeArm {
        FakeArm::new(&Config::defaults().unwrap()).unwrap()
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
        a.recover();
        let s = a.step(None);
        assert_eq!((s.error_flags, a.mode()), (0, ArmMode::Idle));
        a.step(Some(&answer(&s, [0.0; N_JOINTS])));
        assert_eq!(a.mode(), ArmMode::Controlled);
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
        let mut a = arm();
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
        assert!(s.q[3] <= PANDA.q_max_rad[3] + 1e-12);
    }

    #[test]
    fn a_tcp_pushed_into_the_table_is_a_collision_reflex() {
        let home = Config::defaults().unwrap().robot.home_q_rad;
        let tcp_z = panda().unwrap().forward(&home).tcp.translation.vector.z;
        // A table 2 cm below the TCP at home; a slow joint-space pull of the shoulder forward
        // and down into it (rate-limited, damped: no other reflex on the way).
        let mut a = arm().with_table(tcp_z - 0.02);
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
        assert_eq!(s.error_flags, error_flags::COLLISION);
        assert_eq!(a.mode(), ArmMode::Braked);
    }

    #[test]
    fn the_link_torque_is_what_the_motion_needs() {
        let mut a = arm();
        let model = ArmDynamics::new(panda().unwrap());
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
        let tcp = panda()
            .unwrap()
            .forward(&Config::defaults().unwrap().robot.home_q_rad)
            .tcp;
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
        let grasp = GripperCommand {
            action: GripperAction::Grasp as u8,
            width_m: 0.05,
            ..Default::default()
        };
        for (objects, width, grasped) in [
            (vec![object], 0.06, 1),
            (vec![turned], 0.05, 1),
            (vec![can], 0.05, 1),
            (vec![], 0.0, 0),
        ] {
            let mut a = arm().with_objects(objects);
            a.command_gripper(&grasp);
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
