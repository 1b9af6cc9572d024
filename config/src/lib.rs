//! Typed configuration of every igrasp process.
//!
//! The defaults live in `config/igrasp.toml` (embedded in every binary, so a process runs from any
//! working directory). A file given with `--config` overrides any subset of its keys. Every value
//! is range-checked on load; a bad file yields a [`ConfigError`] naming the file, the key and the
//! allowed range, never a panic.

mod check;
mod error;
mod fci;
mod sections;

pub use error::ConfigError;
pub use fci::{ControllerBackend, FciConfig};
pub use sections::{
    ArmClock, ArmEngineKind, AttributeConfig, CameraConfig, Config, ControllerConfig, IpcConfig,
    MAX_ATTRIBUTE_VALUES, MAX_PLANNER_ATTRIBUTES, N_JOINTS, PerceptionConfig, PlannerConfig,
    PoseConfig, QosTable, RobotConfig, ServiceQos, SimConfig, WorkspaceConfig,
};

use check::Checker;
use std::path::{Path, PathBuf};

/// The checked-in defaults, `config/igrasp.toml`.
pub const DEFAULT_TOML: &str = include_str!("../igrasp.toml");
/// The checked-in iceoryx2 settings, `config/iceoryx2.toml`.
pub const ICEORYX2_TOML: &str = include_str!("../iceoryx2.toml");
/// Environment variable that overrides `ipc.prefix` (used to isolate test runs).
pub const IPC_PREFIX_ENV: &str = "IGRASP_IPC_PREFIX";

const DEFAULT_NAME: &str = "<embedded config/igrasp.toml>";

impl Config {
    /// The embedded defaults.
    pub fn defaults() -> Result<Self, ConfigError> {
        Self::from_layers(None)
    }

    /// The defaults overridden by the file at `path`.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            file: path.to_path_buf(),
            source,
        })?;
        Self::from_layers(Some((path, &text)))
    }

    /// The defaults, overridden by `path` if given, then by [`IPC_PREFIX_ENV`] if set.
    pub fn load_for_process(path: Option<&Path>) -> Result<Self, ConfigError> {
        let mut config = match path {
            Some(p) => Self::load(p)?,
            None => Self::defaults()?,
        };
        if let Ok(prefix) = std::env::var(IPC_PREFIX_ENV) {
            config.ipc.prefix = prefix;
            let file = PathBuf::from(format!("${IPC_PREFIX_ENV}"));
            config.check(&Checker::new(&file))?;
        }
        Ok(config)
    }

    /// Parses `text` (named `file` in errors) over the defaults.
    pub fn from_toml_str(file: &Path, text: &str) -> Result<Self, ConfigError> {
        Self::from_layers(Some((file, text)))
    }

    fn from_layers(overlay: Option<(&Path, &str)>) -> Result<Self, ConfigError> {
        let default_file = Path::new(DEFAULT_NAME);
        let mut table = parse_table(default_file, DEFAULT_TOML)?;
        let file = match overlay {
            Some((file, text)) => {
                merge(&mut table, parse_table(file, text)?);
                file
            }
            None => default_file,
        };
        let config: Config = table
            .try_into()
            .map_err(|e: toml::de::Error| ConfigError::Parse {
                file: file.to_path_buf(),
                message: e.to_string().trim_end().replace('\n', " "),
            })?;
        config.check(&Checker::new(file))?;
        Ok(config)
    }

    /// The configuration as TOML (a complete file a user can edit).
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).unwrap_or_default()
    }
}

fn parse_table(file: &Path, text: &str) -> Result<toml::Table, ConfigError> {
    text.parse::<toml::Table>().map_err(|e| ConfigError::Parse {
        file: file.to_path_buf(),
        message: e.to_string().trim_end().to_owned(),
    })
}

/// Overrides `base` by `overlay`, recursing into tables; arrays and scalars are replaced whole.
fn merge(base: &mut toml::Table, overlay: toml::Table) {
    for (key, value) in overlay {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(key, v);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn load_str(text: &str) -> Result<Config, ConfigError> {
        Config::from_toml_str(Path::new("site.toml"), text)
    }

    #[test]
    fn defaults_load_and_match_the_reference() {
        let c = Config::defaults().unwrap();
        assert_eq!(c.planner.depth, 3);
        assert_eq!(
            c.controller.stiffness_nm_per_rad,
            [600.0, 600.0, 600.0, 600.0, 250.0, 150.0, 50.0]
        );
        assert_eq!(c.robot.q_max_rad[5], 3.7525);
        assert_eq!(c.ipc.qos.arm_state.max_publishers, 1);
    }

    #[test]
    fn overlay_changes_only_its_keys() {
        let c = load_str("[planner]\ndepth = 2\n").unwrap();
        assert_eq!(c.planner.depth, 2);
        assert_eq!(c.planner.question_cap, 10);
        assert_eq!(c.camera.width_px, 640);
    }

    #[test]
    fn out_of_range_names_file_key_and_range() {
        let e = load_str("[planner]\ndepth = 9\n").unwrap_err().to_string();
        assert_eq!(
            e,
            "site.toml: `planner.depth` = 9 is outside the allowed range [1, 6]"
        );
        let e = load_str("[controller]\nstiffness_nm_per_rad = [600.0, 600.0, 600.0, 600.0, -1.0, 150.0, 50.0]\n").unwrap_err().to_string();
        assert!(
            e.contains("`controller.stiffness_nm_per_rad[4]` = -1"),
            "{e}"
        );
        let e = load_str("[controller]\nmin_command_success_rate = 1.5\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`controller.min_command_success_rate` = 1.5") && e.contains("[0, 1]"),
            "{e}"
        );
        let e = load_str("[controller]\nmax_grasp_force_n = 100.0\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`controller.max_grasp_force_n` = 100") && e.contains("70"),
            "{e}"
        );
        let e = load_str("[workspace]\ncollision_margin_m = 0.004\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`workspace.collision_margin_m`")
                && e.contains("half of workspace.check_step_m"),
            "{e}"
        );
        let e = load_str("[controller]\ncontrol_stall_timeout_ms = 5\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`controller.control_stall_timeout_ms` = 5"),
            "{e}"
        );
        let e = load_str("[ipc.qos.grounding]\nhistory = 9\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`ipc.qos.grounding.history` = 9") && e.contains("[0, 4]"),
            "{e}"
        );
    }

    #[test]
    fn nan_is_out_of_range() {
        let e = load_str("[planner]\nattribute_noise = nan\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("`planner.attribute_noise` = NaN"), "{e}");
    }

    #[test]
    fn unknown_keys_wrong_types_and_syntax_are_named() {
        let e = load_str("[planner]\ndepht = 3\n").unwrap_err().to_string();
        assert!(
            e.starts_with("site.toml:")
                && e.contains("unknown field `depht`")
                && e.contains("planner"),
            "{e}"
        );
        let e = load_str("[camera]\nwidth_px = \"wide\"\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("camera.width_px") && e.contains("expected u32"),
            "{e}"
        );
        let e = load_str("[camera\n").unwrap_err().to_string();
        assert!(e.starts_with("site.toml:") && e.contains("line 1"), "{e}");
        let e = load_str("[robot]\nq_min_rad = [0.0]\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("robot.q_min_rad"), "{e}");
    }

    #[test]
    fn hardware_limits_may_be_tightened_but_never_loosened() {
        let tighter =
            load_str("[robot]\ntau_max_nm = [40.0, 40.0, 40.0, 40.0, 6.0, 6.0, 6.0]\n").unwrap();
        assert_eq!(tighter.robot.tau_max_nm[0], 40.0);
        for (text, key, limit) in [
            (
                "[robot]\ntau_max_nm = [100.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]\n",
                "robot.tau_max_nm[0]",
                "87",
            ),
            (
                "[robot]\ntorque_rate_max_nm_per_s = 10000.0\n",
                "robot.torque_rate_max_nm_per_s",
                "1000",
            ),
            (
                "[robot]\ndq_max_rad_per_s = [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 3.0]\n",
                "robot.dq_max_rad_per_s[6]",
                "2.61",
            ),
        ] {
            let e = load_str(text).unwrap_err().to_string();
            assert!(
                e.contains(key)
                    && e.contains("looser than the Panda's hardware limit")
                    && e.contains(limit),
                "{e}"
            );
        }
        let e = load_str(
            "[robot]\nq_min_rad = [-3.0, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973]\n",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("robot.q_min_rad[0]") && e.contains("[-2.8973, 2.8973]"),
            "{e}"
        );
    }

    #[test]
    fn inconsistent_values_are_named() {
        let e = load_str(
            "[robot]\nq_max_rad = [2.8973, 1.7628, 2.8973, -3.5, 2.8973, 3.7525, 2.8973]\n",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("robot.q_max_rad[3]"), "{e}");
        let e = load_str("[camera.camera_in_base]\nrotation_xyzw = [0.0, 0.0, 0.0, 0.5]\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("camera.camera_in_base.rotation_xyzw") && e.contains("unit quaternion"),
            "{e}"
        );
        let e = load_str("[ipc]\nprefix = \"a/b\"\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("ipc.prefix"), "{e}");
    }

    #[test]
    fn attribute_lists_are_checked() {
        let e = load_str("[[planner.attributes]]\nname = \"size\"\nvalues = [\"small\"]\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("planner.attributes[0].values (count)") && e.contains("[2, 16]"),
            "{e}"
        );
        let e =
            load_str("[[planner.attributes]]\nname = \"size\"\nvalues = [\"small\", \"small\"]\n")
                .unwrap_err()
                .to_string();
        assert!(
            e.contains("planner.attributes[0].values") && e.contains("repeat"),
            "{e}"
        );
        let c =
            load_str("[[planner.attributes]]\nname = \"size\"\nvalues = [\"small\", \"large\"]\n")
                .unwrap();
        assert_eq!(
            c.planner.attributes.len(),
            1,
            "an overlay replaces the whole list"
        );
    }

    #[test]
    fn missing_file_is_a_read_error() {
        let e = Config::load(Path::new("/nonexistent/igrasp.toml")).unwrap_err();
        assert!(
            matches!(e, ConfigError::Read { .. })
                && e.to_string().starts_with("/nonexistent/igrasp.toml")
        );
    }

    #[test]
    fn dump_round_trips() {
        let c = Config::defaults().unwrap();
        assert_eq!(load_str(&c.to_toml()).unwrap(), c);
    }
}
