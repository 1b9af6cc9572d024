//! The fake arm's state as a Panda's v5 `RobotState` (2373 bytes), and a v5 `RobotCommand`
//! (370 bytes) read back, with franka-rs's packed wire structs: the layouts the real robot
//! speaks, refused at any other size.

use super::settings::RobotSettings;
use franka::wire::robot::v5::{RobotCommand, RobotState};
use robot_model::errors::errors_of;
use robot_model::{ArmDynamics, Frames, PANDA};
use shm_types::{ArmState, N_JOINTS};
use zerocopy::little_endian::{F64, U64};
use zerocopy::{FromBytes, FromZeros};

/// Bytes of a v5 state.
pub const STATE_BYTES: usize = 2373;
/// Bytes of a v5 command.
pub const COMMAND_BYTES: usize = 370;
const _: () = assert!(core::mem::size_of::<RobotState>() == STATE_BYTES);
const _: () = assert!(core::mem::size_of::<RobotCommand>() == COMMAND_BYTES);

/// `RobotMode` on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum RobotMode {
    /// Ready; no motion.
    Idle = 1,
    /// A motion (here: external torque control) runs.
    Move = 2,
    /// A reflex braked the arm.
    Reflex = 4,
    /// The user stop is pressed.
    UserStopped = 5,
}

/// The robot's modes as a state reports them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Modes {
    /// What the robot does.
    pub robot: RobotMode,
    /// Whether a torque-controlled motion runs (motion generator JointVelocity = 2 and the
    /// external controller = 2; else both idle = 0).
    pub torque_control: bool,
}

fn f64s<const N: usize>(v: &[f64; N]) -> [F64; N] {
    franka::wire::f64s_to_wire(v)
}

fn column_major(t: &nalgebra::Isometry3<f64>) -> [f64; 16] {
    let m = t.to_homogeneous();
    core::array::from_fn(|i| m[(i % 4, i / 4)])
}

/// Encodes `arm` (message id `seq + 1`: the robot's ids start at 1 and are its clock in ms),
/// with `reflex_reason` the flags of the last reflex. `tau_J` carries gravity, as a Panda's
/// does.
pub fn encode_state(
    arm: &ArmState,
    modes: Modes,
    reflex_flags: u32,
    load: &RobotSettings,
    model: &ArmDynamics,
    frames: &Frames,
) -> RobotState {
    let mut s = RobotState::new_zeroed();
    let g = model.gravity(&arm.q);
    let tau_j: [f64; N_JOINTS] = core::array::from_fn(|i| arm.tau_measured[i] + g[i]);
    let o_t_ee = column_major(&frames.tcp);
    let f_t_ee = column_major(&PANDA.hand.tcp_in_flange());
    let identity: [f64; 16] = core::array::from_fn(|i| if i % 5 == 0 { 1.0 } else { 0.0 });
    s.message_id = U64::new(arm.seq + 1);
    s.O_T_EE = f64s(&o_t_ee);
    s.O_T_EE_d = f64s(&o_t_ee);
    s.O_T_EE_c = f64s(&o_t_ee);
    s.F_T_EE = f64s(&f_t_ee);
    s.F_T_NE = f64s(&f_t_ee);
    s.EE_T_K = f64s(&identity);
    s.NE_T_EE = f64s(&identity);
    s.m_ee = F64::new(PANDA.hand.mass_kg);
    s.m_load = F64::new(load.load_mass_kg);
    s.F_x_Cload = f64s(&load.load_com_in_flange_m);
    s.I_ee = f64s(&[0.001, 0.0, 0.0, 0.0, 0.0025, 0.0, 0.0, 0.0, 0.0017]);
    s.F_x_Cee = f64s(&[-0.01, 0.0, 0.03]);
    let elbow = [arm.q[2], if arm.q[3] < 0.0 { -1.0 } else { 1.0 }];
    s.elbow = f64s(&elbow);
    s.elbow_d = f64s(&elbow);
    s.elbow_c = f64s(&elbow);
    s.tau_J = f64s(&tau_j);
    s.tau_J_d = f64s(&arm.tau_commanded);
    s.q = f64s(&arm.q);
    s.q_d = f64s(&arm.q);
    s.theta = f64s(&arm.q);
    s.dq = f64s(&arm.dq);
    s.dtheta = f64s(&arm.dq);
    s.O_ddP_O = f64s(&[0.0, 0.0, -9.81]);
    let (mg, ctrl) = if modes.torque_control { (2, 2) } else { (0, 0) };
    s.motion_generator_mode = mg;
    s.controller_mode = ctrl;
    s.errors = errors_of(arm.error_flags).map(u8::from);
    s.reflex_reason = errors_of(reflex_flags).map(u8::from);
    s.robot_mode = modes.robot as u8;
    // libfranka: "a value of zero if no control or motion generator loop is currently running".
    let rate = if modes.torque_control {
        arm.control_command_success_rate
    } else {
        0.0
    };
    s.control_command_success_rate = F64::new(rate);
    s
}

/// A command as the fake arm uses it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DecodedCommand {
    /// The id of the state it answers.
    pub message_id: u64,
    /// Desired joint torques without gravity, Nm.
    pub tau_j_d: [f64; N_JOINTS],
    /// The client ends its motion.
    pub motion_finished: bool,
}

/// Decodes a datagram; None unless it is exactly [`COMMAND_BYTES`] long.
pub fn decode_command(bytes: &[u8]) -> Option<DecodedCommand> {
    let c = RobotCommand::read_from_bytes(bytes).ok()?;
    Some(DecodedCommand {
        message_id: c.message_id.get(),
        tau_j_d: franka::wire::f64s_to_f64(&c.control.tau_J_d),
        motion_finished: c.motion.motion_generation_finished != 0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use robot_model::PANDA;
    use zerocopy::IntoBytes;

    #[test]
    fn a_state_reads_back_through_franka_rs_as_the_arm_was() {
        let model = ArmDynamics::new(PANDA.chain().unwrap());
        let arm = ArmState {
            seq: 41,
            q: [0.1, -0.7, 0.2, -2.3, 0.1, 1.6, 0.8],
            dq: [0.01; 7],
            tau_measured: [0.5; 7],
            tau_commanded: [0.25; 7],
            control_command_success_rate: 0.97,
            error_flags: shm_types::error_flags::COLLISION,
            ..Default::default()
        };
        let frames = model.chain().forward(&arm.q);
        let modes = Modes {
            robot: RobotMode::Reflex,
            torque_control: false,
        };
        let load = RobotSettings {
            load_mass_kg: 0.2,
            load_com_in_flange_m: [0.0, 0.0, 0.1],
            ..Default::default()
        };
        let wire = encode_state(&arm, modes, arm.error_flags, &load, &model, &frames);
        let bytes = wire.as_bytes();
        assert_eq!(bytes.len(), STATE_BYTES);
        let back = RobotState::read_from_bytes(bytes).unwrap();
        let s = franka::RobotState::from_wire_v5(&back);
        assert_eq!(s.time.as_millis(), 42);
        assert_eq!((s.m_load, s.F_x_Cload), (0.2, [0.0, 0.0, 0.1]));
        assert_eq!(s.m_ee, PANDA.hand.mass_kg);
        assert_eq!(s.q, arm.q);
        assert_eq!(s.tau_J_d, arm.tau_commanded);
        // The success rate is the robot's only while a control session runs.
        assert_eq!(s.control_command_success_rate, 0.0);
        let controlled = Modes {
            torque_control: true,
            ..modes
        };
        let wire = encode_state(&arm, controlled, 0, &load, &model, &frames);
        let back = RobotState::read_from_bytes(wire.as_bytes()).unwrap();
        let in_control = franka::RobotState::from_wire_v5(&back);
        assert_eq!(in_control.control_command_success_rate, 0.97);
        assert_eq!(s.robot_mode, franka::RobotMode::Reflex);
        assert_eq!(s.current_errors.names(), ["cartesian_reflex"]);
        assert_eq!(s.last_motion_errors.names(), ["cartesian_reflex"]);
        let g = model.gravity(&arm.q);
        for i in 0..7 {
            assert!((s.tau_J[i] - g[i] - 0.5).abs() < 1e-12);
        }
        // The pose is the controller's forward kinematics, column-major.
        assert!((s.O_T_EE[12] - frames.tcp.translation.x).abs() < 1e-12);
        assert!((s.O_T_EE[14] - frames.tcp.translation.z).abs() < 1e-12);
        // Where the fake robot's corruption hook writes.
        assert_eq!(
            f64::from_le_bytes(bytes[1296..1304].try_into().unwrap()),
            arm.dq[0]
        );
    }

    #[test]
    fn commands_of_any_other_size_are_refused() {
        let mut c = RobotCommand::new_zeroed();
        c.message_id = U64::new(9);
        c.control.tau_J_d = f64s(&[1.5; 7]);
        c.motion.motion_generation_finished = 1;
        let bytes = c.as_bytes();
        let d = decode_command(bytes).unwrap();
        assert_eq!(
            (d.message_id, d.tau_j_d, d.motion_finished),
            (9, [1.5; 7], true)
        );
        assert!(decode_command(&bytes[..369]).is_none());
        let mut long = bytes.to_vec();
        long.push(0);
        assert!(decode_command(&long).is_none());
    }
}
