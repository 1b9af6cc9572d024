//! `[controller] backend` and `[controller.fci]`: which arm the controller drives, and how it
//! sets up a real Panda over the Franka Control Interface.

use crate::check::{Checker, Interval};
use crate::error::ConfigError;
use serde::{Deserialize, Serialize};

pub use robot_model::DOF as N_JOINTS;

/// The arm the controller drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ControllerBackend {
    /// The fake arm process over iceoryx2 (`sim arm`).
    Shm,
    /// A Panda (or `sim fci-robot`) over the Franka Control Interface, protocol version 5.
    Fci,
}

/// How the controller connects to and sets up a Panda over FCI.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FciConfig {
    /// The robot's control box, `host` or `host:port` (port 1337 when absent).
    pub robot_address: String,
    /// The Franka Hand's service, `host` or `host:port` (port 1338 when absent).
    pub gripper_address: String,
    /// Refuse to start unless the kernel is PREEMPT_RT and the control thread gets SCHED_FIFO
    /// and locked memory; otherwise a missing one is warned about once.
    pub strict_realtime: bool,
    /// The robot's own collision reflex: joint torque thresholds, Nm. Above what the
    /// controller tolerates (while the fingers close, too: the controller checks), so the
    /// controller's gentler fault stop comes first.
    pub reflex_torque_nm: [f64; N_JOINTS],
    /// The robot's own collision reflex: Cartesian force (x, y, z, N) and torque (Nm)
    /// thresholds at the end effector.
    pub reflex_wrench: [f64; 6],
    /// Stiffness of the robot's internal joint impedance, used while no external controller
    /// runs, Nm/rad.
    pub internal_stiffness_nm_per_rad: [f64; N_JOINTS],
    /// Mass of a load carried beyond the hand (configured in Desk), kg.
    pub load_mass_kg: f64,
    /// Centre of mass of that load in the flange frame, m.
    pub load_com_in_flange_m: [f64; 3],
    /// Time between attempts to reach a robot that is not answering, ms.
    pub reconnect_period_ms: u32,
    /// franka-rs's own torque-rate limiter (libfranka's `limit_rate`) on the commands sent;
    /// the controller limits the rate itself in any case. Off only to test that it does: a
    /// violation of its own then reaches the robot, which raises its torque-rate reflex. The
    /// controller refuses it off unless `robot_address` is this host's loopback (the fake arm).
    pub rate_limiter: bool,
}

impl FciConfig {
    pub(crate) fn check(&self, c: &Checker) -> Result<(), ConfigError> {
        for (key, address) in [
            ("controller.fci.robot_address", &self.robot_address),
            ("controller.fci.gripper_address", &self.gripper_address),
        ] {
            c.holds(key, valid_address(address), || {
                format!("{address:?} is not a host or host:port")
            })?;
        }
        c.each(
            "controller.fci.reflex_torque_nm",
            &self.reflex_torque_nm,
            Interval::AboveUpTo(0.0, 100.0),
        )?;
        c.each(
            "controller.fci.reflex_wrench",
            &self.reflex_wrench,
            Interval::AboveUpTo(0.0, 100.0),
        )?;
        c.each(
            "controller.fci.internal_stiffness_nm_per_rad",
            &self.internal_stiffness_nm_per_rad,
            Interval::Closed(0.0, 14_250.0),
        )?;
        c.range("controller.fci.load_mass_kg", self.load_mass_kg, 0.0, 3.0)?;
        c.each(
            "controller.fci.load_com_in_flange_m",
            &self.load_com_in_flange_m,
            Interval::Closed(-0.5, 0.5),
        )?;
        c.range(
            "controller.fci.reconnect_period_ms",
            self.reconnect_period_ms,
            10,
            10_000,
        )
    }
}

/// A host name or address, optionally with `:port` (1..=65535).
fn valid_address(address: &str) -> bool {
    let (host, port) = match address.rsplit_once(':') {
        Some((h, p)) => (h, Some(p)),
        None => (address, None),
    };
    let host_ok = !host.is_empty()
        && host
            .chars()
            .all(|ch| ch.is_ascii_alphanumeric() || matches!(ch, '.' | '-' | '_'));
    host_ok && port.is_none_or(|p| p.parse::<u16>().is_ok_and(|p| p > 0))
}

#[cfg(test)]
mod tests {
    use super::valid_address;

    #[test]
    fn addresses_are_hosts_with_an_optional_port() {
        for ok in ["172.16.0.2", "127.0.0.1:40000", "panda-1.lab", "robot:1337"] {
            assert!(valid_address(ok), "{ok}");
        }
        for bad in [
            "",
            ":1337",
            "robot:",
            "robot:0",
            "robot:70000",
            "a b",
            "robot:x",
        ] {
            assert!(!valid_address(bad), "{bad}");
        }
    }
}
