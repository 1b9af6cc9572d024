//! `sim fci-robot`: the fake Panda behind the Franka Control Interface (protocol version 5) and
//! the Franka Hand's protocol (version 3), on loopback ([`crate::fci`]).

use super::arm::{ArmArgs, start};
use super::other;
use crate::Scene;
use crate::fci::gripper_service::{GripperService, hand_request_named};
use crate::fci::{RobotHang, RobotService, StateFaults};
use node::process::{CommonArgs, ProcessError};
use std::net::{IpAddr, TcpListener, UdpSocket};

/// Where the fake FCI robot listens, and the disorder it puts into its state stream.
#[derive(clap::Args)]
pub struct FciArgs {
    /// Loopback address to serve on (a fake robot is never put on a lab's network).
    #[arg(long, default_value = "127.0.0.1")]
    bind: IpAddr,
    /// TCP port of the command service (the robot's is 1337; 0 picks a free one).
    #[arg(long, default_value_t = 1337)]
    robot_port: u16,
    /// TCP port of the hand's service (the hand's is 1338; 0 picks a free one).
    #[arg(long, default_value_t = 1338)]
    gripper_port: u16,
    /// Send every N-th state twice.
    #[arg(long, value_name = "N", default_value_t = 0)]
    duplicate_every: u64,
    /// Hold every N-th state back and send it after the next one.
    #[arg(long, value_name = "N", default_value_t = 0)]
    reorder_every: u64,
    /// Send the state of this cycle and the 4 after it with a NaN joint velocity (five, so a
    /// client late for one still reads one).
    #[arg(long, value_name = "CYCLE", default_value_t = 0)]
    corrupt_state_at: u64,
    /// Report this end-effector mass (kg), as a robot whose Desk is set to another end
    /// effector than the Franka Hand.
    #[arg(long, value_name = "KG")]
    end_effector_kg: Option<f64>,
    /// Refuse every set_load after the first (the set-up's), as a robot that is not idle.
    #[arg(long)]
    refuse_loads: bool,
    /// Report every load set after the set-up's 0.1 kg heavier than it was set.
    #[arg(long)]
    misreport_loads: bool,
    /// From this request on, the robot's server answers nothing (its state stream goes on), as
    /// a robot whose kernel keeps the connection but whose server hangs: connect, move,
    /// finish_motion, stop_move, set_collision_behavior, set_joint_impedance, set_load,
    /// automatic_error_recovery; or the hand's: gripper_connect, homing, grasp, gripper_move,
    /// gripper_stop.
    #[arg(long, value_name = "CALL")]
    stop_answering: Option<String>,
}

/// Serves the fake robot in `scene` until the process is asked to stop, then writes its report.
pub fn run(
    common: &CommonArgs,
    scene: &Scene,
    options: &ArmArgs,
    fci: &FciArgs,
) -> Result<(), ProcessError> {
    if !fci.bind.is_loopback() {
        return Err(ProcessError::Other(format!(
            "--bind {}: a fake robot serves on loopback only",
            fci.bind
        )));
    }
    let (p, arm) = start("sim_fci_robot", common, scene, options)?;
    let bind = |port: u16, what: &str| {
        let e =
            |e: std::io::Error| ProcessError::Other(format!("{what} on {}:{port}: {e}", fci.bind));
        let tcp = TcpListener::bind((fci.bind, port)).map_err(e)?;
        let udp = UdpSocket::bind((fci.bind, 0)).map_err(e)?;
        Ok::<_, ProcessError>((tcp, udp))
    };
    let (robot_tcp, robot_udp) = bind(fci.robot_port, "the command service")?;
    let (gripper_tcp, gripper_udp) = bind(fci.gripper_port, "the hand's service")?;
    tracing::info!(
        robot = %robot_tcp.local_addr().map_err(other)?,
        gripper = %gripper_tcp.local_addr().map_err(other)?,
        "serving FCI v5 and the Franka Hand v3"
    );
    let mut robot = RobotService::new(robot_tcp, robot_udp).map_err(other)?;
    let mut gripper = GripperService::new(gripper_tcp, gripper_udp).map_err(other)?;
    let faults = StateFaults {
        duplicate_every: fci.duplicate_every,
        reorder_every: fci.reorder_every,
        corrupt_at: fci.corrupt_state_at,
        end_effector_kg: fci.end_effector_kg,
        misreport_loads: fci.misreport_loads,
    };
    robot.refuse_loads_after_first(fci.refuse_loads);
    if let Some(call) = &fci.stop_answering {
        let hang = RobotHang::named(call);
        let hand = hand_request_named(call);
        if hang.is_none() && hand.is_none() {
            return Err(ProcessError::Other(format!(
                "--stop-answering {call:?}: not a call of the robot or the hand"
            )));
        }
        robot.stop_answering_at(hang);
        gripper.stop_answering_at(hand);
    }
    let clock = p.config.sim.arm_clock;
    let (arm, run) = crate::fci::run(&p, arm, clock, robot, gripper, faults)?;
    tracing::info!("latency {}", run.arm.latency);
    options.report.write(&run.report(&arm))
}
