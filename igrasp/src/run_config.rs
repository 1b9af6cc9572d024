//! What the launcher's runs (the demo, an evaluation trial, a hardware-in-the-loop run) share
//! about their processes' configuration and their judgement.

use igrasp_config::Config;
use std::path::Path;

/// A grasped object must rise at least this much with the hand to count as lifted, m.
pub const MIN_LIFT_M: f64 = 0.10;

/// The controller's arm-lost time-out in lockstep runs, ms: it outlasts a loaded host
/// descheduling the simulation for a while (docs/hil.md).
pub const LOCKSTEP_ARM_LOST_TIMEOUT_MS: u32 = 500;

/// Writes `config` to `file` for a run's processes. With a `lockstep` arm, whose time stands
/// still while the machine deschedules it (or while a physics step with many contacts takes
/// long): a pause of the simulation, not a robot gone silent, so the controller's watchdog gets
/// its configurable maximum, and the io side's watch over the control thread half of its
/// (a host that deschedules the controller for 100 ms is no hung control thread).
pub fn write_run_config(config: &mut Config, lockstep: bool, file: &Path) -> std::io::Result<()> {
    if lockstep {
        config.controller.arm_lost_timeout_ms = LOCKSTEP_ARM_LOST_TIMEOUT_MS;
        config.controller.control_stall_timeout_ms = LOCKSTEP_ARM_LOST_TIMEOUT_MS;
    }
    if let Some(dir) = file.parent() {
        std::fs::create_dir_all(dir)?;
    }
    std::fs::write(file, config.to_toml())
}
