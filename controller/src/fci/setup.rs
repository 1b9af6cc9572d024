//! Reaching a Panda and setting it up from `[controller.fci]`: protocol version 5 only (no v10
//! probe), franka-rs's own real-time check off (the controller audits real-time itself), no
//! per-cycle log (the controller keeps its own), then the robot's collision reflex, its internal
//! joint impedance and the load, every time a connection is made. The load is the configured
//! one (a tool beyond the hand) plus the object in the hand, sent again whenever that changes.

use crate::runtime::{CallSlot, RobotCall};
use franka::{FciVersion, FrankaResult, RealtimeConfig, Robot, RobotOptions, VersionPolicy};
use igrasp_config::{ControllerConfig, FciConfig};
use nalgebra::Vector3;
use robot_model::{PANDA, Payload};

/// The load `set_load` is given: mass, kg, centre of mass in the flange frame, m, and inertia
/// about it (column-major, kg m^2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotLoad {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Centre of mass, flange frame, m.
    pub com_in_flange_m: [f64; 3],
    /// Inertia about the centre of mass, kg m^2.
    pub inertia: [f64; 9],
}

impl RobotLoad {
    /// The configured load with `held` (the object in the hand) added to it.
    pub fn of(fci: &FciConfig, held: Option<&Payload>) -> Self {
        let (mut mass, mut moment) = (
            fci.load_mass_kg,
            Vector3::from(fci.load_com_in_flange_m) * fci.load_mass_kg,
        );
        if let Some(p) = held {
            mass += p.mass;
            moment += Vector3::from(PANDA.hand.tcp_to_flange(&p.com_in_tcp)) * p.mass;
        }
        let com = if mass > 0.0 {
            moment / mass
        } else {
            Vector3::zeros()
        };
        Self {
            mass_kg: mass,
            com_in_flange_m: [com.x, com.y, com.z],
            inertia: load_inertia(mass),
        }
    }
}

/// Connects to the robot at `config.robot_address`.
pub fn connect(config: &FciConfig) -> FrankaResult<Robot> {
    let options = RobotOptions::new(RealtimeConfig::Ignore)
        .with_version(VersionPolicy::Exact(FciVersion::V5))
        .with_log_size(0);
    Robot::with_options(&config.robot_address, options)
}

/// Sets the robot's collision reflex, internal joint impedance and load from `config`, with
/// `held` in the hand; each call named in `slot` while it waits for the robot.
pub fn set_up(
    robot: &Robot,
    config: &ControllerConfig,
    held: Option<&Payload>,
    slot: &CallSlot,
) -> FrankaResult<()> {
    let fci = &config.fci;
    let torque = fci.reflex_torque_nm;
    let wrench = fci.reflex_wrench;
    // The same threshold for contact (lower) and reflex (upper), while accelerating or not.
    slot.during(RobotCall::SetCollisionBehavior, || {
        robot.set_collision_behavior(
            torque, torque, torque, torque, wrench, wrench, wrench, wrench,
        )
    })?;
    slot.during(RobotCall::SetJointImpedance, || {
        robot.set_joint_impedance(fci.internal_stiffness_nm_per_rad)
    })?;
    send_load(robot, fci, held, slot)
}

/// Tells the robot the configured load plus `held` (named `set_load` in `slot`). Refused
/// while a motion runs.
pub fn send_load(
    robot: &Robot,
    fci: &FciConfig,
    held: Option<&Payload>,
    slot: &CallSlot,
) -> FrankaResult<()> {
    let load = RobotLoad::of(fci, held);
    slot.during(RobotCall::SetLoad, || {
        robot.set_load(load.mass_kg, load.com_in_flange_m, load.inertia)
    })
}

/// The inertia of a load known by its mass only, taken as a solid sphere of 5 cm radius
/// (2/5 m r^2), about its centre of mass, column-major 3x3, kg m^2.
fn load_inertia(mass_kg: f64) -> [f64; 9] {
    let i = 0.4 * mass_kg * 0.05 * 0.05;
    [i, 0.0, 0.0, 0.0, i, 0.0, 0.0, 0.0, i]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tcp_is_where_the_hand_puts_it_and_the_two_frames_invert() {
        assert!(PANDA.hand.flange_to_tcp(PANDA.hand.tcp_in_flange_m).norm() < 1e-15);
        // The flange's x axis is the TCP's (1, 1, 0)/sqrt(2) direction: the hand is turned.
        let x = PANDA.hand.flange_to_tcp([1.0, 0.0, 0.1034]);
        let h = core::f64::consts::FRAC_1_SQRT_2;
        assert!((x - Vector3::new(h, h, 0.0)).norm() < 1e-12, "{x}");
        let p = Vector3::new(0.01, -0.02, 0.03);
        let back = PANDA.hand.flange_to_tcp(PANDA.hand.tcp_to_flange(&p));
        assert!((back - p).norm() < 1e-15);
    }

    #[test]
    fn a_held_object_adds_its_mass_at_the_tcp_to_the_configured_load() {
        let mut fci = igrasp_config::Config::defaults().unwrap().controller.fci;
        assert_eq!(RobotLoad::of(&fci, None).mass_kg, 0.0);
        let object = Payload {
            mass: 0.3,
            com_in_tcp: Vector3::zeros(),
        };
        let alone = RobotLoad::of(&fci, Some(&object));
        assert_eq!(alone.mass_kg, 0.3);
        assert!(
            (Vector3::from(alone.com_in_flange_m) - Vector3::from(PANDA.hand.tcp_in_flange_m))
                .norm()
                < 1e-12
        );
        fci.load_mass_kg = 0.1;
        fci.load_com_in_flange_m = [0.0, 0.0, 0.02];
        let both = RobotLoad::of(&fci, Some(&object));
        assert!((both.mass_kg - 0.4).abs() < 1e-12);
        let z = (0.1 * 0.02 + 0.3 * 0.1034) / 0.4;
        assert!((both.com_in_flange_m[2] - z).abs() < 1e-12, "{both:?}");
        assert!(both.inertia[0] > alone.inertia[0]);
    }
}
