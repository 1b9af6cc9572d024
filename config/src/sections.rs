//! The sections of `igrasp.toml`. Field names carry their unit; ranges are checked in `check`.

use crate::check::{Checker, Interval};
use crate::error::ConfigError;
use serde::{Deserialize, Serialize};

pub use robot_model::DOF as N_JOINTS;
use robot_model::PANDA;

/// Robot limits and poses (REFERENCE.md section 3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    /// Lower joint limits, rad.
    pub q_min_rad: [f64; N_JOINTS],
    /// Upper joint limits, rad.
    pub q_max_rad: [f64; N_JOINTS],
    /// Joint velocity limits, rad/s.
    pub dq_max_rad_per_s: [f64; N_JOINTS],
    /// Joint acceleration limits, rad/s^2.
    pub ddq_max_rad_per_s2: [f64; N_JOINTS],
    /// Joint jerk limits, rad/s^3.
    pub jerk_max_rad_per_s3: [f64; N_JOINTS],
    /// Joint torque limits, Nm.
    pub tau_max_nm: [f64; N_JOINTS],
    /// Largest change of a commanded torque, Nm/s.
    pub torque_rate_max_nm_per_s: f64,
    /// The home (ready) configuration, rad.
    pub home_q_rad: [f64; N_JOINTS],
}

impl RobotConfig {
    fn check(&self, c: &Checker) -> Result<(), ConfigError> {
        for i in 0..N_JOINTS {
            let (lower, upper) = (PANDA.limits.q_min_rad[i], PANDA.limits.q_max_rad[i]);
            c.range(
                &format!("robot.q_min_rad[{i}]"),
                self.q_min_rad[i],
                lower,
                upper,
            )?;
            c.range(
                &format!("robot.q_max_rad[{i}]"),
                self.q_max_rad[i],
                lower,
                upper,
            )?;
            c.holds(
                &format!("robot.q_max_rad[{i}]"),
                self.q_max_rad[i] > self.q_min_rad[i],
                || {
                    format!(
                        "upper limit {} is not above lower limit {}",
                        self.q_max_rad[i], self.q_min_rad[i]
                    )
                },
            )?;
            c.range(
                &format!("robot.home_q_rad[{i}]"),
                self.home_q_rad[i],
                self.q_min_rad[i],
                self.q_max_rad[i],
            )?;
        }
        tightens(
            c,
            "robot.dq_max_rad_per_s",
            &self.dq_max_rad_per_s,
            &PANDA.limits.dq_max_rad_per_s,
        )?;
        tightens(
            c,
            "robot.ddq_max_rad_per_s2",
            &self.ddq_max_rad_per_s2,
            &PANDA.limits.ddq_max_rad_per_s2,
        )?;
        tightens(
            c,
            "robot.jerk_max_rad_per_s3",
            &self.jerk_max_rad_per_s3,
            &PANDA.limits.jerk_max_rad_per_s3,
        )?;
        tightens(
            c,
            "robot.tau_max_nm",
            &self.tau_max_nm,
            &PANDA.limits.tau_max_nm,
        )?;
        tightens(
            c,
            "robot.torque_rate_max_nm_per_s",
            &[self.torque_rate_max_nm_per_s],
            &[PANDA.limits.torque_rate_max_nm_per_s],
        )
    }
}

/// Every value is positive and no looser than the robot's hardware limit beside it. A single
/// value is named without an index.
fn tightens(c: &Checker, key: &str, values: &[f64], hardware: &[f64]) -> Result<(), ConfigError> {
    for (i, (&v, &limit)) in values.iter().zip(hardware).enumerate() {
        let key = if values.len() == 1 {
            key.to_owned()
        } else {
            format!("{key}[{i}]")
        };
        c.above(&key, v, 0.0, f64::MAX)?;
        c.holds(&key, v <= limit, || {
            format!("{v} is looser than the Panda's hardware limit {limit}; configuration may only tighten it")
        })?;
    }
    Ok(())
}

/// The 1 kHz joint-impedance controller. Its period is the robot's
/// (`robot_model::PANDA.interface.control_period_ns`), not a setting.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerConfig {
    /// Joint stiffness K, Nm/rad.
    pub stiffness_nm_per_rad: [f64; N_JOINTS],
    /// Joint damping D, Nm s/rad.
    pub damping_nms_per_rad: [f64; N_JOINTS],
    /// Cut-off of the first-order low-pass on commanded torques, Hz.
    pub lowpass_cutoff_hz: f64,
    /// A jump of the arm's state sequence by more than this many cycles is a fault; smaller gaps
    /// are counted. At most the robot's own tolerance, 20.
    pub max_lost_commands: u32,
    /// No arm state for this long is a fault (arm lost), ms; at most
    /// `robot_model::PANDA.interface.max_arm_lost_timeout_ms`.
    pub arm_lost_timeout_ms: u32,
    /// Fewest of the last 100 commands the robot must have received in time, as a fraction
    /// (its `control_command_success_rate`); below it the controller faults and stops
    /// commanding before the torques the robot reuses for lost commands make the arm oscillate
    /// (a stop profile would need the commands being lost): over FCI the robot then takes the
    /// arm, a fake arm over iceoryx2 brakes on its communication reflex. 0 disables.
    pub min_command_success_rate: f64,
    /// The control thread silent for longer than this (outside a call to the robot that has a
    /// deadline of its own) is a fault (`control_thread_stalled`), ms, in [10, 1000].
    pub control_stall_timeout_ms: u32,
    /// Largest |q_desired - q| while the arm is controlled, per joint, rad; beyond it the
    /// controller faults (following error).
    pub following_error_rad: [f64; N_JOINTS],
    /// Largest external torque (measured minus what the model expects) per joint, Nm; beyond it
    /// the controller faults (collision).
    pub external_torque_threshold_nm: [f64; N_JOINTS],
    /// After a contact fault (`external_torque`) the arm, once braked, is held with this
    /// fraction of its stiffness (gravity still compensated) so that a trapped hand can push
    /// it away, in (0, 1].
    pub contact_hold_stiffness_fraction: f64,
    /// Cap on a request's `speed_fraction` (human-interaction speed), in (0, 1].
    pub max_speed_fraction: f64,
    /// Objects seen longer ago than this plan nothing (`stale_scene`: a person may have
    /// stepped in since), s, in (0, 60]. Before any grounding only the table is known.
    pub max_scene_age_s: f64,
    /// Largest grasp force a request may ask for, N, in (0, the Franka Hand's continuous
    /// `robot_model::PANDA.hand.continuous_force_n`]: a request above it is refused by
    /// name, never clamped.
    pub max_grasp_force_n: f64,
    /// Cap on the TCP's speed along any planned motion, m/s.
    pub max_tcp_speed_m_per_s: f64,
    /// Largest change of any joint between a motion's start and its goal, rad: keeps IK on the
    /// arm's current branch instead of swinging the arm over.
    pub max_joint_sweep_rad: f64,
    /// Sleep between polls for the next arm state, us; 0 busy-polls.
    pub poll_period_us: u32,
    /// SCHED_FIFO priority (1..=99), 0 to leave the scheduler alone.
    pub realtime_priority: u32,
    /// CPU to pin the control thread to, -1 not to pin.
    pub cpu: i32,
    /// Lock all pages in memory.
    pub lock_memory: bool,
    /// The arm driven: the fake arm over iceoryx2, or a Panda over FCI.
    pub backend: crate::ControllerBackend,
    /// How a Panda is reached and set up over FCI (used with `backend = "fci"`).
    pub fci: crate::FciConfig,
}

impl ControllerConfig {
    fn check(&self, c: &Checker) -> Result<(), ConfigError> {
        c.each(
            "controller.stiffness_nm_per_rad",
            &self.stiffness_nm_per_rad,
            Interval::Closed(0.0, 5000.0),
        )?;
        c.each(
            "controller.damping_nms_per_rad",
            &self.damping_nms_per_rad,
            Interval::Closed(0.0, 500.0),
        )?;
        c.above(
            "controller.lowpass_cutoff_hz",
            self.lowpass_cutoff_hz,
            0.0,
            500.0,
        )?;
        c.range(
            "controller.max_lost_commands",
            self.max_lost_commands,
            1,
            robot_model::PANDA.interface.max_lost_commands,
        )?;
        c.range(
            "controller.arm_lost_timeout_ms",
            self.arm_lost_timeout_ms,
            2,
            robot_model::PANDA.interface.max_arm_lost_timeout_ms,
        )?;
        c.range(
            "controller.min_command_success_rate",
            self.min_command_success_rate,
            0.0,
            1.0,
        )?;
        c.range(
            "controller.control_stall_timeout_ms",
            self.control_stall_timeout_ms,
            10,
            1000,
        )?;
        c.each(
            "controller.following_error_rad",
            &self.following_error_rad,
            Interval::AboveUpTo(0.0, 1.0),
        )?;
        for i in 0..N_JOINTS {
            c.above(
                &format!("controller.external_torque_threshold_nm[{i}]"),
                self.external_torque_threshold_nm[i],
                0.0,
                // An external torque may exceed what the motor can apply; twice that is absurd.
                2.0 * PANDA.limits.tau_max_nm[i],
            )?;
        }
        c.above(
            "controller.contact_hold_stiffness_fraction",
            self.contact_hold_stiffness_fraction,
            0.0,
            1.0,
        )?;
        c.above(
            "controller.max_speed_fraction",
            self.max_speed_fraction,
            0.0,
            1.0,
        )?;
        c.above(
            "controller.max_scene_age_s",
            self.max_scene_age_s,
            0.0,
            60.0,
        )?;
        c.above(
            "controller.max_grasp_force_n",
            self.max_grasp_force_n,
            0.0,
            robot_model::PANDA.hand.continuous_force_n,
        )?;
        c.above(
            "controller.max_tcp_speed_m_per_s",
            self.max_tcp_speed_m_per_s,
            0.0,
            1.7,
        )?;
        c.above(
            "controller.max_joint_sweep_rad",
            self.max_joint_sweep_rad,
            0.0,
            std::f64::consts::TAU,
        )?;
        self.fci.check(c)
    }
}

/// Where the robot may go: the table it stands on and a box around it, base frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorkspaceConfig {
    /// Height of the table top in the base frame, m; every link but the base stays above it.
    pub table_top_z_m: f64,
    /// Lowest corner of the box every link's shape (and the TCP) must stay in, base frame, m.
    pub box_min_m: [f64; 3],
    /// Highest corner of that box, base frame, m.
    pub box_max_m: [f64; 3],
    /// Padding added to every collision shape, m; covers the sweep between checked samples.
    pub collision_margin_m: f64,
    /// Largest travel of any point of the arm between two checked samples of a motion, m (a
    /// bound from each joint's step and reach); at most twice `collision_margin_m`.
    pub check_step_m: f64,
    /// Largest joint travel between two checked samples of a motion, rad.
    pub check_step_rad: f64,
}

impl WorkspaceConfig {
    fn check(&self, c: &Checker) -> Result<(), ConfigError> {
        c.range("workspace.table_top_z_m", self.table_top_z_m, -1.0, 1.0)?;
        c.each(
            "workspace.box_min_m",
            &self.box_min_m,
            Interval::Closed(-2.0, 2.0),
        )?;
        c.each(
            "workspace.box_max_m",
            &self.box_max_m,
            Interval::Closed(-2.0, 2.0),
        )?;
        for i in 0..3 {
            c.holds(
                &format!("workspace.box_max_m[{i}]"),
                self.box_max_m[i] > self.box_min_m[i],
                || {
                    format!(
                        "{} is not above box_min_m[{i}] = {}",
                        self.box_max_m[i], self.box_min_m[i]
                    )
                },
            )?;
        }
        c.range(
            "workspace.collision_margin_m",
            self.collision_margin_m,
            0.0,
            0.1,
        )?;
        c.above("workspace.check_step_m", self.check_step_m, 0.0, 0.05)?;
        c.above("workspace.check_step_rad", self.check_step_rad, 0.0, 0.1)?;
        // No point of the arm moves further than check_step_m between two checked samples: a
        // padding of half of it on both sides covers the way between them.
        c.holds(
            "workspace.collision_margin_m",
            self.collision_margin_m >= 0.5 * self.check_step_m,
            || {
                format!(
                    "{} m is less than half of workspace.check_step_m ({} m), the largest sweep \
                     between two checked samples: the padding would not cover it",
                    self.collision_margin_m, self.check_step_m
                )
            },
        )
    }
}

/// The Attr-POMDP planner.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlannerConfig {
    /// Search depth, questions before the forced grasp.
    pub depth: u32,
    /// Most questions per query before the robot grasps its best guess.
    pub question_cap: u32,
    /// Reward of an attribute question.
    pub ask_attribute_reward: f64,
    /// Reward of a pointing question.
    pub ask_point_reward: f64,
    /// Reward of grasping the target.
    pub grasp_correct_reward: f64,
    /// Reward of grasping another object.
    pub grasp_wrong_reward: f64,
    /// Scale of the location softmax, per normalised image distance.
    pub location_lambda: f64,
    /// Attribute answer noise eps.
    pub attribute_noise: f64,
    /// p(yes | pointed object is the target).
    pub point_yes_probability: f64,
    /// RandAsk grasps once max(b) reaches this.
    pub randask_confidence: f64,
    /// How long the robot waits for an answer before asking again, and again before it gives
    /// up and goes home, s.
    pub answer_timeout_s: f64,
    /// How long a running dialogue goes without a grounding (perception publishes one every
    /// frame) before the robot says it cannot see and goes home, s.
    pub perception_timeout_s: f64,
    /// Grasps tried per query before the robot gives up.
    pub max_grasp_attempts: u32,
    /// Attributes that can be asked about, in tie-break order.
    pub attributes: Vec<AttributeConfig>,
}

/// Most attributes the planner holds.
pub const MAX_PLANNER_ATTRIBUTES: usize = 4;
/// Most values one attribute may have.
pub const MAX_ATTRIBUTE_VALUES: usize = 16;

/// An attribute concept and its values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AttributeConfig {
    /// Name ("color", "location", "size").
    pub name: String,
    /// Value words, in the order of every probability row of this attribute.
    pub values: Vec<String>,
}

impl PlannerConfig {
    fn check(&self, c: &Checker) -> Result<(), ConfigError> {
        c.range("planner.depth", self.depth, 1, 6)?;
        c.range("planner.question_cap", self.question_cap, 0, 100)?;
        c.range(
            "planner.ask_attribute_reward",
            self.ask_attribute_reward,
            -10.0,
            0.0,
        )?;
        c.range(
            "planner.ask_point_reward",
            self.ask_point_reward,
            -10.0,
            0.0,
        )?;
        c.range(
            "planner.grasp_correct_reward",
            self.grasp_correct_reward,
            0.0,
            100.0,
        )?;
        c.range(
            "planner.grasp_wrong_reward",
            self.grasp_wrong_reward,
            -100.0,
            0.0,
        )?;
        c.above("planner.location_lambda", self.location_lambda, 0.0, 1000.0)?;
        c.range("planner.attribute_noise", self.attribute_noise, 0.0, 1.0)?;
        c.range(
            "planner.point_yes_probability",
            self.point_yes_probability,
            0.5,
            1.0,
        )?;
        c.range(
            "planner.randask_confidence",
            self.randask_confidence,
            0.0,
            1.0,
        )?;
        c.range(
            "planner.answer_timeout_s",
            self.answer_timeout_s,
            0.1,
            600.0,
        )?;
        c.range(
            "planner.perception_timeout_s",
            self.perception_timeout_s,
            0.1,
            60.0,
        )?;
        c.range("planner.max_grasp_attempts", self.max_grasp_attempts, 1, 10)?;
        c.range(
            "planner.attributes (count)",
            self.attributes.len(),
            1,
            MAX_PLANNER_ATTRIBUTES,
        )?;
        for (i, a) in self.attributes.iter().enumerate() {
            let key = format!("planner.attributes[{i}]");
            c.range(
                &format!("{key}.values (count)"),
                a.values.len(),
                2,
                MAX_ATTRIBUTE_VALUES,
            )?;
            let mut seen = std::collections::HashSet::new();
            c.holds(
                &format!("{key}.values"),
                a.values.iter().all(|v| seen.insert(v)),
                || "values repeat".to_owned(),
            )?;
            let unique = self.attributes.iter().filter(|b| b.name == a.name).count() == 1;
            c.holds(&format!("{key}.name"), unique && !a.name.is_empty(), || {
                format!("{:?} is empty or repeated", a.name)
            })?;
        }
        Ok(())
    }
}

/// A pose in a parent frame: `p_parent = R(rotation_xyzw) p_child + translation_m`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseConfig {
    /// Translation, m.
    pub translation_m: [f64; 3],
    /// Unit quaternion (x, y, z, w).
    pub rotation_xyzw: [f64; 4],
}

impl PoseConfig {
    fn check(&self, c: &Checker, key: &str) -> Result<(), ConfigError> {
        c.each(
            &format!("{key}.translation_m"),
            &self.translation_m,
            Interval::Closed(-100.0, 100.0),
        )?;
        c.each(
            &format!("{key}.rotation_xyzw"),
            &self.rotation_xyzw,
            Interval::Closed(-1.0, 1.0),
        )?;
        let norm = self.rotation_xyzw.iter().map(|v| v * v).sum::<f64>().sqrt();
        c.holds(
            &format!("{key}.rotation_xyzw"),
            (norm - 1.0).abs() <= 1e-6,
            || format!("is not a unit quaternion (norm {norm})"),
        )
    }
}

/// The RGB-D camera.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraConfig {
    /// Image width, pixels.
    pub width_px: u32,
    /// Image height, pixels.
    pub height_px: u32,
    /// Focal length along u, pixels.
    pub fx_px: f64,
    /// Focal length along v, pixels.
    pub fy_px: f64,
    /// Principal point u, pixels.
    pub cx_px: f64,
    /// Principal point v, pixels.
    pub cy_px: f64,
    /// Metres per depth unit.
    pub depth_scale_m: f64,
    /// Frame rate, Hz.
    pub fps: f64,
    /// Camera optical frame in the robot base frame.
    pub camera_in_base: PoseConfig,
}

impl CameraConfig {
    fn check(&self, c: &Checker) -> Result<(), ConfigError> {
        c.range("camera.width_px", self.width_px, 16, 4096)?;
        c.range("camera.height_px", self.height_px, 16, 4096)?;
        c.above("camera.fx_px", self.fx_px, 0.0, 1e5)?;
        c.above("camera.fy_px", self.fy_px, 0.0, 1e5)?;
        c.range("camera.cx_px", self.cx_px, 0.0, f64::from(self.width_px))?;
        c.range("camera.cy_px", self.cy_px, 0.0, f64::from(self.height_px))?;
        c.above("camera.depth_scale_m", self.depth_scale_m, 0.0, 1.0)?;
        c.above("camera.fps", self.fps, 0.0, 1000.0)?;
        self.camera_in_base.check(c, "camera.camera_in_base")
    }
}

/// Perception: objectness, attributes, grounding models and grasp poses.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PerceptionConfig {
    /// Folder of the grounding models and their `manifest.toml`; empty: the shipped
    /// `models/synthetic` of the workspace. A relative path is taken from the working directory.
    pub models_dir: String,
    /// The ONNX Runtime 1.31 shared library; empty: the one `tools/setup.sh` installs.
    pub onnxruntime_library: String,
    /// Distance from the table plane within which a point is table, m (RANSAC inlier band).
    pub plane_inlier_m: f64,
    /// RANSAC hypotheses tried per frame.
    pub plane_iterations: u32,
    /// Lowest point height above the table plane that counts as an object, m.
    pub min_height_m: f64,
    /// Highest, m (ignores the robot's own links above the table).
    pub max_height_m: f64,
    /// Largest 3D distance between neighbouring pixels of one object, m.
    pub max_gap_m: f64,
    /// Fewest pixels an object must cover; smaller clusters are noise.
    pub min_pixels: u32,
    /// Clearance the open fingers and the hand keep from the neighbours, and the fingertips
    /// (at least `workspace.collision_margin_m` too) from the table, m.
    pub grasp_clearance_m: f64,
    /// Free opening a graspable side leaves in the gripper's 0.08 m (both sides together), m.
    pub grasp_margin_m: f64,
}

impl PerceptionConfig {
    fn check(&self, c: &Checker) -> Result<(), ConfigError> {
        c.above("perception.plane_inlier_m", self.plane_inlier_m, 0.0, 0.1)?;
        c.range(
            "perception.plane_iterations",
            self.plane_iterations,
            1,
            10_000,
        )?;
        c.above("perception.min_height_m", self.min_height_m, 0.0, 0.5)?;
        c.range(
            "perception.max_height_m",
            self.max_height_m,
            self.min_height_m,
            2.0,
        )?;
        c.above("perception.max_gap_m", self.max_gap_m, 0.0, 0.5)?;
        c.range("perception.min_pixels", self.min_pixels, 1, 1_000_000)?;
        c.range(
            "perception.grasp_clearance_m",
            self.grasp_clearance_m,
            0.0,
            0.1,
        )?;
        c.range("perception.grasp_margin_m", self.grasp_margin_m, 0.0, 0.05)
    }
}

/// The simulation: fake arm, synthetic camera, simulated user.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimConfig {
    /// Probability that the simulated user answers truthfully.
    pub user_reliability: f64,
    /// Probability that the simulated user answers a question with a fresh description of its
    /// target instead ("the one next to the bowl").
    pub user_description_rate: f64,
    /// Seed of every random choice in the simulation.
    pub seed: u64,
    /// The fake arm's physics.
    pub arm_engine: ArmEngineKind,
    /// How the fake arm keeps time.
    pub arm_clock: ArmClock,
}

/// The fake arm's physics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ArmEngineKind {
    /// rapier3d with the URDF, the table and the scene's objects: independent of the
    /// controller's model.
    Rapier,
    /// The controller's own dynamics model with kinematic fingers; objects stay put.
    Model,
}

/// How the fake arm keeps time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ArmClock {
    /// A state every 1 ms of wall-clock time, as the robot.
    Realtime,
    /// The next state as soon as the controller has answered the last one (under torque
    /// control waiting at most 50 ms, then the command is lost; otherwise at most 1 ms): the
    /// same physics, faster than real time where the
    /// machine allows, and paused rather than failed when it deschedules the controller.
    Lockstep,
}

impl SimConfig {
    fn check(&self, c: &Checker) -> Result<(), ConfigError> {
        c.range("sim.user_reliability", self.user_reliability, 0.0, 1.0)?;
        c.range(
            "sim.user_description_rate",
            self.user_description_rate,
            0.0,
            1.0,
        )
    }
}

/// Quality of service of one iceoryx2 publish-subscribe service.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServiceQos {
    /// Samples a subscriber buffers.
    pub buffer: usize,
    /// Samples a late-joining subscriber receives.
    pub history: usize,
    /// Publishers the service admits.
    pub max_publishers: usize,
    /// Subscribers the service admits.
    pub max_subscribers: usize,
    /// Samples a publisher may hold on loan at once.
    pub max_loans: usize,
}

impl ServiceQos {
    fn check(&self, c: &Checker, key: &str) -> Result<(), ConfigError> {
        c.range(&format!("{key}.buffer"), self.buffer, 1, 1024)?;
        c.range(&format!("{key}.history"), self.history, 0, self.buffer)?;
        c.range(&format!("{key}.max_publishers"), self.max_publishers, 1, 64)?;
        c.range(
            &format!("{key}.max_subscribers"),
            self.max_subscribers,
            1,
            64,
        )?;
        c.range(&format!("{key}.max_loans"), self.max_loans, 1, 64)
    }
}

/// QoS of every service, by the topic's config key.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QosTable {
    /// Camera frames.
    pub camera_frames: ServiceQos,
    /// Grounding results.
    pub grounding: ServiceQos,
    /// User queries.
    pub query: ServiceQos,
    /// Dialogue questions.
    pub question: ServiceQos,
    /// Dialogue answers.
    pub answer: ServiceQos,
    /// Motion requests.
    pub motion_request: ServiceQos,
    /// Motion status.
    pub motion_status: ServiceQos,
    /// 1 kHz arm state.
    pub arm_state: ServiceQos,
    /// Torque commands.
    pub torque_command: ServiceQos,
    /// Gripper commands.
    pub gripper_command: ServiceQos,
    /// Stop requests (never dropped).
    pub motion_stop: ServiceQos,
    /// Controller state.
    pub controller_state: ServiceQos,
    /// Arm recovery requests (never dropped).
    pub arm_recovery: ServiceQos,
    /// The simulated world's ground truth.
    pub scene_truth: ServiceQos,
    /// Where the simulated world's objects are now.
    pub object_poses: ServiceQos,
    /// What the dialogue did and believed.
    pub dialogue_event: ServiceQos,
}

impl QosTable {
    /// Every entry with its key, in declaration order.
    pub fn entries(&self) -> [(&'static str, &ServiceQos); 16] {
        [
            ("camera_frames", &self.camera_frames),
            ("grounding", &self.grounding),
            ("query", &self.query),
            ("question", &self.question),
            ("answer", &self.answer),
            ("motion_request", &self.motion_request),
            ("motion_status", &self.motion_status),
            ("arm_state", &self.arm_state),
            ("torque_command", &self.torque_command),
            ("gripper_command", &self.gripper_command),
            ("motion_stop", &self.motion_stop),
            ("controller_state", &self.controller_state),
            ("arm_recovery", &self.arm_recovery),
            ("scene_truth", &self.scene_truth),
            ("object_poses", &self.object_poses),
            ("dialogue_event", &self.dialogue_event),
        ]
    }
}

/// Inter-process communication.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IpcConfig {
    /// iceoryx2 resource prefix (letters, digits, `_`, `-`; 1 to 32 characters).
    pub prefix: String,
    /// Remove resources of dead nodes on start.
    pub cleanup_dead_nodes_on_start: bool,
    /// Per-service QoS.
    pub qos: QosTable,
}

impl IpcConfig {
    fn check(&self, c: &Checker) -> Result<(), ConfigError> {
        let ok = (1..=32).contains(&self.prefix.len())
            && self
                .prefix
                .chars()
                .all(|ch| ch.is_ascii_alphanumeric() || ch == '_' || ch == '-');
        c.holds("ipc.prefix", ok, || {
            format!("{:?} must be 1 to 32 of [A-Za-z0-9_-]", self.prefix)
        })?;
        for (key, qos) in self.qos.entries() {
            qos.check(c, &format!("ipc.qos.{key}"))?;
        }
        Ok(())
    }
}

/// The whole configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Robot limits.
    pub robot: RobotConfig,
    /// Controller gains.
    pub controller: ControllerConfig,
    /// Where the robot may go.
    pub workspace: WorkspaceConfig,
    /// Planner model.
    pub planner: PlannerConfig,
    /// Camera.
    pub camera: CameraConfig,
    /// Perception.
    pub perception: PerceptionConfig,
    /// Simulation.
    pub sim: SimConfig,
    /// IPC.
    pub ipc: IpcConfig,
}

impl Config {
    pub(crate) fn check(&self, c: &Checker) -> Result<(), ConfigError> {
        self.robot.check(c)?;
        self.controller.check(c)?;
        self.workspace.check(c)?;
        self.planner.check(c)?;
        self.camera.check(c)?;
        self.perception.check(c)?;
        self.sim.check(c)?;
        self.ipc.check(c)
    }
}
