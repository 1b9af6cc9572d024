//! What an FCI client has set on the robot: the collision reflex, the internal impedance and
//! the load. A leaf: the command service records it, the state stream reports the load.

/// What the client last set, for the log and the report.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RobotSettings {
    /// Upper nominal joint torque thresholds of the collision reflex, Nm.
    pub reflex_torque_nm: [f64; 7],
    /// Upper nominal Cartesian force and torque thresholds, N and Nm.
    pub reflex_wrench: [f64; 6],
    /// The internal joint impedance, Nm/rad.
    pub joint_stiffness_nm_per_rad: [f64; 7],
    /// The load's mass, kg.
    pub load_mass_kg: f64,
    /// The load's centre of mass in the flange frame, m.
    pub load_com_in_flange_m: [f64; 3],
}
