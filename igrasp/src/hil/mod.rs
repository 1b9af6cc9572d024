//! `igrasp hil`: the controller against the fake arm process, as a lab runs it before a
//! deployment. It starts both, points at random free spots of the table, grasps seeded objects,
//! and reports what the arm measured (cycles, lost commands, success rate, state -> command
//! latency), what the controller measured (compute per cycle), the worst pointing error and
//! whether each grasped object rose with the hand.

pub mod driver;

use crate::arguments::ArgumentError;
use crate::arm_backend::ArmBackend;
use crate::hil::driver::{DriveError, Driver};
use crate::interrupt::Interrupt;
use crate::process_profile::Profile;
use crate::run_config::MIN_LIFT_M;
use crate::supervisor::{self, LaunchError, SupervisorConfig};
use igrasp_config::{Config, IPC_PREFIX_ENV};
use node::ipc::Ipc;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};
use shm_types::{MotionKind, ObjectPoses};
use sim::Scene;
use sim::truth_grasp::{TruthGrasp, truth_grasp};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Clearance kept between a pointed-at spot and any object's footprint, m.
const POINT_CLEARANCE_M: f64 = 0.06;
/// Refused spots in a row after which the run gives up.
const MAX_REFUSALS: usize = 50;
/// Spare opening the fingers need beyond an object's width, m.
const GRASP_MARGIN_M: f64 = 0.01;

/// `igrasp hil`'s arguments.
#[derive(Debug, Clone, clap::Args)]
pub struct HilArgs {
    /// Robot seconds of pointing.
    #[arg(long, default_value_t = 10.0)]
    pub seconds: f64,
    /// Exactly this many pointing motions instead of --seconds.
    #[arg(long)]
    pub points: Option<usize>,
    /// Grasps of different objects (by width), after the pointing.
    #[arg(long, default_value_t = 1)]
    pub grasps: usize,
    /// Seed of the scene, the spots and the grasped objects.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Scene file for the arm's world instead of a seeded scene.
    #[arg(long, value_name = "FILE")]
    pub scene: Option<PathBuf>,
    /// Step the arm as soon as the controller answers (faster than real time).
    #[arg(long)]
    pub lockstep: bool,
    /// The controller's backend: the fake arm over iceoryx2, or the same world behind the
    /// Franka Control Interface on loopback.
    #[arg(long, value_enum, default_value_t = ArmBackend::Shm)]
    pub backend: ArmBackend,
    /// Keep a core busy with a spinning thread for the whole run.
    #[arg(long)]
    pub cpu_hog: bool,
    /// The arm discards this many commands in a row, as if they came late, once every
    /// `--drop-every` cycles (a starved controller, the same on any machine).
    #[arg(long, value_name = "N", default_value_t = 0, requires = "drop_every")]
    pub drop_commands: u64,
    /// Cycles from one run of discarded commands to the next.
    #[arg(long, value_name = "CYCLES", default_value_t = 0)]
    pub drop_every: u64,
    /// Pin the fake arm to this CPU (with a controller pinned to another by its `cpu`).
    #[arg(long, value_name = "N")]
    pub arm_cpu: Option<usize>,
    /// Run the fake arm under SCHED_FIFO at this priority (with a real-time controller).
    #[arg(long, value_name = "P")]
    pub arm_realtime_priority: Option<u32>,
    /// Write the state -> command latency histogram as an SVG picture here.
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
    /// TOML file overriding any subset of the defaults, for both processes.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Directory of the process binaries (default: the launcher's own).
    #[arg(long, value_name = "DIR")]
    pub bin_dir: Option<PathBuf>,
    /// Print one JSON object on the last line (the only output format).
    #[arg(long)]
    pub json: bool,
}

impl HilArgs {
    /// The run's options with the binaries in `bin_dir`, or what is wrong with the arguments.
    pub fn options(&self, bin_dir: PathBuf) -> Result<HilOptions, ArgumentError> {
        let drops = sim::CommandDrops::new(self.drop_commands, self.drop_every).map_err(|e| {
            ArgumentError::new(
                "--drop-commands",
                format!("{} is more than --drop-every {}", e.run, e.every),
            )
        })?;
        if !(self.seconds.is_finite() && self.seconds >= 0.0) {
            return Err(ArgumentError::new(
                "--seconds",
                format!("{} must be a non-negative number", self.seconds),
            ));
        }
        Ok(HilOptions {
            seconds: self.seconds,
            points: self.points,
            grasps: self.grasps,
            seed: self.seed,
            scene: self.scene.clone(),
            lockstep: self.lockstep,
            backend: self.backend,
            cpu_hog: self.cpu_hog,
            drops,
            arm_cpu: self.arm_cpu,
            arm_realtime_priority: self.arm_realtime_priority,
            bin_dir,
            config_file: self.config.clone(),
        })
    }
}

/// What a run does.
#[derive(Debug, Clone)]
pub struct HilOptions {
    /// Robot seconds to keep pointing for (when `points` is None).
    pub seconds: f64,
    /// Exactly this many pointing motions instead.
    pub points: Option<usize>,
    /// Grasps of different objects (by width), after the pointing (the last one's object stays
    /// in the hand).
    pub grasps: usize,
    /// Seed of the scene (unless `scene` is given), the spots and the grasped objects.
    pub seed: u64,
    /// Scene file for the arm's world instead of a seeded one.
    pub scene: Option<PathBuf>,
    /// Step the arm as soon as the controller answers.
    pub lockstep: bool,
    /// The controller's backend.
    pub backend: ArmBackend,
    /// Keep a core busy with a spinning thread for the whole run.
    pub cpu_hog: bool,
    /// Commands the arm discards.
    pub drops: sim::CommandDrops,
    /// Pin the fake arm to this CPU.
    pub arm_cpu: Option<usize>,
    /// SCHED_FIFO priority of the fake arm.
    pub arm_realtime_priority: Option<u32>,
    /// Where the process binaries are.
    pub bin_dir: PathBuf,
    /// `--config FILE` for both processes.
    pub config_file: Option<PathBuf>,
}

/// Why a run could not be carried out.
#[derive(Debug, thiserror::Error)]
pub enum HilError {
    /// Configuration.
    #[error(transparent)]
    Config(#[from] igrasp_config::ConfigError),
    /// The scene.
    #[error("scene: {0}")]
    Scene(String),
    /// Starting the processes.
    #[error(transparent)]
    Launch(#[from] LaunchError),
    /// Driving the run.
    #[error(transparent)]
    Drive(#[from] DriveError),
    /// IPC.
    #[error(transparent)]
    Ipc(#[from] node::ipc::IpcError),
    /// A process's report.
    #[error("{0}")]
    Report(String),
}

/// The run's result: the JSON line and whether it passed (every motion completed, every grasped
/// object lifted, no reflex).
#[derive(Debug)]
pub struct HilReport {
    /// The JSON object.
    pub json: Value,
    /// Exit 0 when true.
    pub ok: bool,
}

fn load_scene(options: &HilOptions) -> Result<Scene, HilError> {
    Scene::from_file_or_seed(options.scene.as_deref(), Some(options.seed))
        .map_err(|e| HilError::Scene(e.to_string()))
}

/// `n` graspable objects of the scene spread over their widths (seeded when there are more).
fn pick_grasps(scene: &Scene, n: usize, rng: &mut ChaCha8Rng) -> Vec<TruthGrasp> {
    let table = f64::from(scene.table.top_z_m);
    let mut all: Vec<TruthGrasp> = scene
        .objects
        .iter()
        .filter_map(|o| truth_grasp(o, table, GRASP_MARGIN_M))
        .collect();
    all.sort_by(|a, b| a.width_m.total_cmp(&b.width_m));
    match n {
        0 => Vec::new(),
        1 if !all.is_empty() => vec![all[rng.random_range(0..all.len())]],
        _ if n >= all.len() => all,
        _ => (0..n).map(|k| all[k * (all.len() - 1) / (n - 1)]).collect(),
    }
}

/// A random spot of the table at least [`POINT_CLEARANCE_M`] from every object's footprint.
fn free_spot(scene: &Scene, rng: &mut ChaCha8Rng) -> [f64; 3] {
    let z = f64::from(scene.table.top_z_m);
    let mut best = [0.5, 0.0, z];
    for _ in 0..200 {
        let p = [rng.random_range(0.35..0.65), rng.random_range(-0.3..0.3), z];
        let free = scene.objects.iter().all(|o| {
            let d = ((p[0] - f64::from(o.position_m[0])).powi(2)
                + (p[1] - f64::from(o.position_m[1])).powi(2))
            .sqrt();
            d > f64::from(o.footprint_radius_m()) + POINT_CLEARANCE_M
        });
        best = p;
        if free {
            break;
        }
    }
    best
}

fn object_z(poses: Option<&ObjectPoses>, id: u32) -> Option<f64> {
    poses?
        .objects()
        .iter()
        .find(|o| o.id == id)
        .map(|o| o.position_in_base_m[2])
}

/// What the driving part measured.
#[derive(Default)]
struct Driven {
    points: usize,
    /// Spots refused in a row by the controller's check.
    refused: usize,
    point_failures: Vec<String>,
    point_error_m: f64,
    point_error_at_done_m: f64,
    grasps: Vec<Value>,
    /// Every grasp succeeded (None: none was asked for).
    grasp_ok: Option<bool>,
}

fn drive(
    driver: &mut Driver<'_>,
    scene: &Scene,
    options: &HilOptions,
    rng: &mut ChaCha8Rng,
    interrupt: &Interrupt,
) -> Result<Driven, HilError> {
    let grasps = pick_grasps(scene, options.grasps, rng);
    let mut out = Driven {
        grasp_ok: (!grasps.is_empty()).then_some(true),
        ..Default::default()
    };
    let start_seq = driver.state().arm_seq;
    let robot_s = |d: &Driver<'_>| d.state().arm_seq.saturating_sub(start_seq) as f64 * 1e-3;
    let enough = |d: &Driver<'_>, n: usize| match options.points {
        Some(p) => n >= p,
        None => robot_s(d) >= options.seconds,
    };
    while !enough(driver, out.points) && !interrupt.requested() {
        let (o, at_done, error) = match driver.point(free_spot(scene, rng)) {
            Err(DriveError::Interrupted) => break,
            other => other?,
        };
        if o.refused() {
            // The controller's check found the way there blocked: try another spot.
            out.refused += 1;
            if out.refused > MAX_REFUSALS {
                out.point_failures
                    .push(format!("{} spots in a row refused", out.refused));
                break;
            }
            continue;
        }
        out.refused = 0;
        out.points += 1;
        if out.points.is_power_of_two() {
            eprintln!("[hil] {} points", out.points);
        }
        if o.done() {
            out.point_error_m = out.point_error_m.max(error);
            out.point_error_at_done_m = out.point_error_at_done_m.max(at_done);
        } else {
            out.point_failures.push(o.why());
        }
    }
    // Last: a held object would hang below the hand into the table at the next pointing pose.
    for g in &grasps {
        if interrupt.requested() {
            break;
        }
        let before = object_z(driver.poses()?.as_ref(), g.id);
        let grasped = driver.execute(MotionKind::Grasp, g.tcp_in_base, g.width_m, u64::from(g.id));
        let o = match grasped {
            Err(DriveError::Interrupted) => break,
            other => other?,
        };
        let after = object_z(driver.poses()?.as_ref(), g.id);
        let lift = after.zip(before).map(|(a, b)| a - b);
        let ok = o.done() && lift.is_some_and(|l| l >= MIN_LIFT_M);
        out.grasp_ok = out.grasp_ok.map(|all| all && ok);
        let name = scene
            .objects
            .iter()
            .find(|s| s.id == g.id)
            .map(|s| s.entry.name.clone());
        out.grasps.push(json!({
            "object": name, "id": g.id, "width_m": g.width_m,
            "status": o.why(), "grasped": o.done(), "lifted_m": lift, "ok": ok,
            "request_id": o.status.request_id,
            "held_error_rad": held_error_rad(&o.after),
        }));
    }
    Ok(out)
}

/// Each joint's error from the setpoint, rad, in `state`: after a grasp, the sag under the
/// object (none once its weight is carried).
fn held_error_rad(state: &shm_types::ControllerState) -> [f64; 7] {
    core::array::from_fn(|i| state.q_rad[i] - state.q_desired_rad[i])
}

/// Adds to each grasp the object's mass in the world (`mass_kg`, from the arm's report) and the
/// load the controller identified in the hand after the lift (`identified_kg`; null when none).
fn weigh_grasps(grasps: &mut [Value], arm: &Value, controller: &Value) {
    let empty = Vec::new();
    let masses = arm["object_masses_kg"].as_array().unwrap_or(&empty);
    let loads = controller["loads_identified"].as_array().unwrap_or(&empty);
    for g in grasps {
        let mass = masses
            .iter()
            .find(|m| m[0] == g["id"])
            .map(|m| m[1].clone());
        let identified = loads
            .iter()
            .find(|l| l["request_id"] == g["request_id"])
            .map(|l| l["mass_kg"].clone());
        g["mass_kg"] = mass.unwrap_or(Value::Null);
        g["identified_kg"] = identified.unwrap_or(Value::Null);
    }
}

fn read_report(path: &Path) -> Result<Value, HilError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| HilError::Report(format!("{}: {e}", path.display())))?;
    serde_json::from_str(&text).map_err(|e| HilError::Report(format!("{}: {e}", path.display())))
}

/// Runs the processes and the motions; the report is built from what each measured.
/// A signal (`interrupt`) ends the run after the motion under way: the report is of what
/// completed, and says so.
pub fn run(options: &HilOptions, interrupt: &Interrupt) -> Result<HilReport, HilError> {
    let mut config = Config::load_for_process(options.config_file.as_deref())?;
    config.ipc.prefix = format!("hil{}_", std::process::id());
    let scene = load_scene(options)?;
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    let dir = std::env::temp_dir().join(format!("igrasp_hil_{}", std::process::id()));
    let config_file = dir.join("config.toml");
    crate::run_config::write_run_config(&mut config, options.lockstep, &config_file)
        .map_err(|e| HilError::Report(format!("{}: {e}", config_file.display())))?;
    let (arm_report, controller_report) = (dir.join("arm.json"), dir.join("controller.json"));
    let mut arm_args = vec!["--report".to_string(), arm_report.display().to_string()];
    match &options.scene {
        Some(f) => arm_args.extend(["--scene".into(), f.display().to_string()]),
        None => arm_args.extend(["--scene-seed".into(), options.seed.to_string()]),
    }
    if options.lockstep {
        arm_args.push("--lockstep".into());
    }
    if options.drops.run > 0 {
        let sim::CommandDrops { run, every } = options.drops;
        arm_args.extend([
            "--drop-commands".into(),
            run.to_string(),
            "--drop-every".into(),
            every.to_string(),
        ]);
    }
    if let Some(cpu) = options.arm_cpu {
        arm_args.extend(["--cpu".into(), cpu.to_string()]);
    }
    if let Some(p) = options.arm_realtime_priority {
        arm_args.extend(["--realtime-priority".into(), p.to_string()]);
    }
    let backend = options
        .backend
        .args()
        .map_err(|e| HilError::Report(format!("no free loopback port: {e}")))?;
    arm_args.extend(backend.arm);
    let mut controller_args = vec!["--report".into(), controller_report.display().to_string()];
    controller_args.extend(backend.controller);
    let supervision = SupervisorConfig {
        extra_args: vec![("arm", arm_args), ("controller", controller_args)],
        env: vec![(IPC_PREFIX_ENV, config.ipc.prefix.clone())],
        ..SupervisorConfig::new(options.bin_dir.clone(), Some(config_file.clone()))
    };
    let (stop, died) = (AtomicBool::new(false), AtomicBool::new(false));
    let started = Instant::now();
    let (run_report, driven) = std::thread::scope(|scope| {
        let hog = options.cpu_hog.then(|| {
            scope.spawn(|| {
                while !stop.load(Ordering::Relaxed) {
                    std::hint::spin_loop();
                }
            })
        });
        let processes = scope.spawn(|| {
            let r = supervisor::run(
                Profile::Hil.processes_on(options.backend),
                &supervision,
                &stop,
            );
            died.store(true, Ordering::Relaxed);
            r
        });
        let driven = Ipc::open_unsignalled("igrasp_hil", &config.ipc)
            .map_err(HilError::from)
            .and_then(|ipc| {
                let camera = perception_proc::configured_camera(&config);
                let mut driver = Driver::connect(&ipc, &died, interrupt, &scene, camera)?;
                drive(&mut driver, &scene, options, &mut rng, interrupt)
            });
        stop.store(true, Ordering::Relaxed);
        if let Some(h) = hog {
            let _ = h.join();
        }
        (supervisor::joined(processes), driven)
    });
    let run_report = run_report?;
    let driven = driven?;
    let arm = read_report(&arm_report)?;
    let controller = read_report(&controller_report)?;
    let _ = std::fs::remove_dir_all(&dir);
    let num = |v: &Value, path: &[&str]| -> f64 {
        path.iter()
            .fold(v, |v, k| &v[*k])
            .as_f64()
            .unwrap_or(f64::NAN)
    };
    let reflexes = arm["reflexes"].as_u64().unwrap_or(u64::MAX);
    let mut grasps = driven.grasps;
    weigh_grasps(&mut grasps, &arm, &controller);
    let json = json!({
        "interrupted": interrupt.name(),
        "cycles": arm["cycles"],
        "received": arm["received"],
        "lost_commands": arm["lost_commands"],
        "success_rate": arm["success_rate"],
        "min_window_success_rate": arm["min_window_success_rate"],
        "latency_us_p50": num(&arm, &["latency", "p50_us"]),
        "latency_us_p99": num(&arm, &["latency", "p99_us"]),
        "latency_us_p999": num(&arm, &["latency", "p999_us"]),
        "latency_us_max": num(&arm, &["latency", "max_us"]),
        "compute_us_p50": num(&controller, &["compute", "p50_us"]),
        "compute_us_p99": num(&controller, &["compute", "p99_us"]),
        "compute_us_max": num(&controller, &["compute", "max_us"]),
        "point_error_mm_max": driven.point_error_m * 1e3,
        "point_error_at_done_mm_max": driven.point_error_at_done_m * 1e3,
        "points": driven.points,
        "point_failures": driven.point_failures.iter().take(5).collect::<Vec<_>>(),
        "point_failure_count": driven.point_failures.len(),
        "grasp_ok": driven.grasp_ok,
        "grasps": grasps,
        "reflexes": reflexes,
        "arm_flags": arm["flags"],
        "first_reflex": arm["first_reflex"],
        "reflex_detail": arm["reflex_detail"],
        "overruns": arm["overruns"],
        "engine": arm["engine"],
        "clock": arm["clock"],
        "backend": options.backend.name(),
        "fci": arm["fci"],
        "cpu_hog": options.cpu_hog,
        "drop_commands": options.drops.run,
        "drop_every": options.drops.every,
        "controller_realtime": controller["realtime"],
        "wall_s": started.elapsed().as_secs_f64(),
        "latency_histogram_10us": arm["latency_histogram_10us"],
    });
    let ok = run_report.failure.is_none()
        && reflexes == 0
        && driven.point_failures.is_empty()
        && driven.grasp_ok != Some(false);
    Ok(HilReport { json, ok })
}
