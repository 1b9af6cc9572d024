//! Reaching a Panda and setting it up from `[controller.fci]`: protocol version 5 only (no v10
//! probe), franka-rs's own real-time check off (the controller audits real-time itself), no
//! per-cycle log (the controller keeps its own), then the robot's collision reflex, its internal
//! joint impedance and the load, every time a connection is made.

use franka::{FciVersion, FrankaResult, RealtimeConfig, Robot, RobotOptions, VersionPolicy};
use igrasp_config::{ControllerConfig, FciConfig};

/// Connects to the robot at `config.robot_address`.
pub fn connect(config: &FciConfig) -> FrankaResult<Robot> {
    let options = RobotOptions::new(RealtimeConfig::Ignore)
        .with_version(VersionPolicy::Exact(FciVersion::V5))
        .with_log_size(0);
    Robot::with_options(&config.robot_address, options)
}

/// Sets the robot's collision reflex, internal joint impedance and load from `config`.
pub fn set_up(robot: &Robot, config: &ControllerConfig) -> FrankaResult<()> {
    let fci = &config.fci;
    let torque = fci.reflex_torque_nm;
    let wrench = fci.reflex_wrench;
    // The same threshold for contact (lower) and reflex (upper), while accelerating or not.
    robot.set_collision_behavior(
        torque, torque, torque, torque, wrench, wrench, wrench, wrench,
    )?;
    robot.set_joint_impedance(fci.internal_stiffness_nm_per_rad)?;
    robot.set_load(
        fci.load_mass_kg,
        fci.load_com_in_flange_m,
        load_inertia(fci.load_mass_kg),
    )
}

/// The inertia of a load known by its mass only, taken as a solid sphere of 5 cm radius
/// (2/5 m r^2), about its centre of mass, column-major 3x3, kg m^2.
fn load_inertia(mass_kg: f64) -> [f64; 9] {
    let i = 0.4 * mass_kg * 0.05 * 0.05;
    [i, 0.0, 0.0, 0.0, i, 0.0, 0.0, 0.0, i]
}
