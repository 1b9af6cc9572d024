//! One trial of the evaluation through the real processes: the demo profile (fake arm with
//! physics, camera, perception, planner with the method under test, controller, simulated user)
//! on the configuration's scene, watched from outside through the dialogue's events and the
//! world's object poses. Success is judged from the world's ground truth: the target rose in
//! the gripper.

use crate::arm_backend::ArmBackend;
use crate::eval::configurations::EvalConfiguration;
use crate::interrupt::Interrupt;
use crate::latency_profile::TrailCollector;
use crate::process_profile::Profile;
use crate::run_config::write_run_config;
use crate::supervisor::{self, LaunchError, ProcessExit, SupervisorConfig};
use crate::watch::RunWatch;
use igrasp_config::{Config, IPC_PREFIX_ENV};
use node::ipc::Ipc;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// How a trial runs.
#[derive(Debug, Clone)]
pub struct TrialOptions {
    /// The method under test (`planner_proc --method`).
    pub method: String,
    /// Where the process binaries are.
    pub bin_dir: PathBuf,
    /// `--config FILE` for every process.
    pub config_file: Option<PathBuf>,
    /// Step the fake arm as soon as the controller answers (else on the real-time clock).
    pub lockstep: bool,
    /// The controller's backend.
    pub backend: ArmBackend,
    /// Wall-clock limit of one trial.
    pub timeout: Duration,
    /// Seed of the user's and the camera's randomness.
    pub seed: u64,
    /// Folder for every process's log of the trial (None: logs are dropped).
    pub log_dir: Option<PathBuf>,
    /// Folder for the trial's pictures (camera with boxes, beliefs, joints, verdict).
    pub pictures: Option<PathBuf>,
    /// Collect every sample's latency trail ([`crate::latency_profile`]).
    pub profile: bool,
}

/// How a trial ended.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialOutcome {
    /// The target rose at least [`crate::run_config::MIN_LIFT_M`] (the world's truth).
    pub success: bool,
    /// The object the dialogue decided to grasp was the target.
    pub correct: bool,
    /// The argmax of the initial belief was the target (Table III's grounding-only row).
    pub grounding_correct: bool,
    /// Questions asked.
    pub questions: u32,
    /// Catalog name of the decided object, if one was decided and matched.
    pub grasped: Option<String>,
    /// How far the target rose, m.
    pub target_lift_m: f64,
    /// The dialogue's last event ("Grasped", "GaveUp", ... or "timeout").
    pub end: String,
    /// What was asked for, what was grasped, whether it was the target.
    pub verdict: String,
    /// Every process exited cleanly.
    pub clean_exits: bool,
    /// A process that failed, with its status, if one did.
    pub failure: Option<String>,
    /// Wall-clock seconds.
    pub wall_s: f64,
    /// The latency trail, when profiled.
    pub trails: Vec<crate::latency_profile::TrailSample>,
    /// A signal ended the trial before it ended by itself: it counts for nothing.
    pub interrupted: bool,
}

/// Why a trial could not be run at all.
#[derive(Debug, thiserror::Error)]
pub enum TrialError {
    /// Configuration.
    #[error(transparent)]
    Config(#[from] igrasp_config::ConfigError),
    /// The configuration's scene.
    #[error("scene: {0}")]
    Scene(String),
    /// Starting the processes.
    #[error(transparent)]
    Launch(#[from] LaunchError),
    /// IPC.
    #[error(transparent)]
    Ipc(#[from] node::ipc::IpcError),
    /// No free loopback port for a fake FCI robot.
    #[error("no free loopback port for the fake robot: {0}")]
    Port(std::io::Error),
}

/// Runs `configuration` once; `prefix` isolates its services from any other run.
pub fn run_trial(
    configuration: &EvalConfiguration,
    options: &TrialOptions,
    prefix: &str,
    interrupt: &Interrupt,
) -> Result<TrialOutcome, TrialError> {
    let mut config = Config::load_for_process(options.config_file.as_deref())?;
    config.ipc.prefix = prefix.to_owned();
    // Each trial's user and camera noise get their own seed; every process reads this file.
    config.sim.seed = options.seed.wrapping_add(configuration.scene_seed);
    let dir = std::env::temp_dir().join(format!("igrasp_eval_{prefix}"));
    let config_file = dir.join("config.toml");
    write_run_config(&mut config, options.lockstep, &config_file)
        .map_err(|e| TrialError::Scene(format!("{}: {e}", config_file.display())))?;
    let catalog = sim::Catalog::builtin().map_err(|e| TrialError::Scene(e.to_string()))?;
    let scene = configuration
        .scene(&catalog)
        .map_err(|e| TrialError::Scene(e.to_string()))?;
    let mut scene_args = vec![
        "--scene-seed".to_string(),
        configuration.scene_seed.to_string(),
        "--target".into(),
        configuration.target.to_string(),
        "--query".into(),
        configuration.query.clone(),
    ];
    let camera_args = scene_args.clone();
    if options.lockstep {
        scene_args.push("--lockstep".into());
    }
    let backend = options.backend.args().map_err(TrialError::Port)?;
    scene_args.extend(backend.arm);
    let supervision = SupervisorConfig {
        extra_args: vec![
            ("arm", scene_args),
            ("camera", camera_args),
            ("planner", vec!["--method".into(), options.method.clone()]),
            ("controller", backend.controller),
        ],
        env: vec![(IPC_PREFIX_ENV, prefix.to_owned())],
        log_dir: Some(options.log_dir.clone().unwrap_or_else(|| dir.clone())),
        ..SupervisorConfig::new(options.bin_dir.clone(), Some(config_file.clone()))
    };
    let (stop, died) = (AtomicBool::new(false), AtomicBool::new(false));
    let started = Instant::now();
    let (report, watched) = std::thread::scope(|scope| {
        let processes = scope.spawn(|| {
            let r = supervisor::run(
                Profile::Demo.processes_on(options.backend),
                &supervision,
                &stop,
            );
            died.store(true, Ordering::Relaxed);
            r
        });
        let payload_len = sim::frame_header(&config.camera).payload_len();
        let watched = Ipc::open_unsignalled("igrasp_eval", &config.ipc)
            .and_then(|ipc| {
                let mut watch = RunWatch::open(&ipc, payload_len)?;
                let mut trails = match options.profile {
                    true => Some(TrailCollector::open(&ipc)?),
                    false => None,
                };
                watch.follow(
                    &ipc,
                    options.timeout,
                    || !died.load(Ordering::Relaxed) && !interrupt.requested(),
                    || trails.as_mut().map_or(Ok(()), TrailCollector::poll),
                )?;
                Ok((watch.seen, trails.map(|t| t.samples).unwrap_or_default()))
            })
            .map_err(TrialError::from);
        stop.store(true, Ordering::Relaxed);
        (supervisor::joined(processes), watched)
    });
    if options.log_dir.is_none() {
        let _ = std::fs::remove_dir_all(&dir);
    }
    let report = report?;
    let (watched, trails) = watched?;
    let failure = report
        .failure
        .as_ref()
        .or_else(|| report.exits.iter().find(|e| !e.clean))
        .map(|e: &ProcessExit| format!("{}: {}", e.name, e.status));
    if let Some(dir) = &options.pictures {
        crate::watch::pictures::write(dir, &watched, &config)
            .map_err(|e| TrialError::Scene(format!("pictures: {e}")))?;
    }
    let decided = watched.decided();
    Ok(TrialOutcome {
        success: watched.succeeded(),
        correct: decided == Some(configuration.target),
        grounding_correct: watched.grounding_choice() == Some(configuration.target),
        questions: watched.questions(),
        grasped: decided
            .and_then(|k| scene.objects.get(k))
            .map(|o| o.entry.name.clone()),
        target_lift_m: watched.target_lift_m().unwrap_or(0.0),
        end: watched
            .end()
            .and_then(|e| e.kind().ok())
            .map_or("timeout".into(), |k| format!("{k:?}")),
        verdict: watched.verdict(),
        clean_exits: report.success(),
        failure,
        wall_s: started.elapsed().as_secs_f64(),
        trails,
        interrupted: interrupt.requested(),
    })
}
