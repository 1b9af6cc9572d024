//! The simulation processes: `sim arm`, `sim camera`, `sim user`.

use clap::{Parser, Subcommand};
use core::time::Duration;
use igrasp_config::ArmClock;
use node::process::{CommonArgs, Process, ProcessError, ReportArg, exit_with};
use shm_types::{
    COLORS, CameraFrameHeader, DialogueAnswer, DialogueQuestion, GroundingResult, MotionKind,
    MotionRequest, ObjectPoses, PinholeCamera, PlacedObject, Query, QuestionKind, SceneTruth,
    Stage, monotonic_now_ns, vocabulary,
};
use sim::recorded::Recording;
use sim::{FakeArm, Renderer, Scene, SensorNoise, SimulatedUser, TargetTruth};
use std::path::PathBuf;
use std::process::ExitCode;

/// Fake arm, synthetic camera and simulated user.
#[derive(Parser)]
#[command(version)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    #[command(subcommand)]
    role: Role,
}

#[derive(Subcommand)]
enum Role {
    /// The fake Panda: publishes its state at 1 kHz and applies torque commands.
    Arm {
        #[command(flatten)]
        scene: SceneArgs,
        #[command(flatten)]
        options: ArmArgs,
    },
    /// The same fake Panda behind the Franka Control Interface (protocol version 5) and the
    /// Franka Hand's protocol (version 3), on loopback: what the controller's `fci` backend
    /// drives.
    FciRobot {
        #[command(flatten)]
        scene: SceneArgs,
        #[command(flatten)]
        options: ArmArgs,
        #[command(flatten)]
        fci: FciArgs,
    },
    /// The RGB-D camera: publishes frames of the scene (or of a recording) at the configured
    /// rate, and the scene's ground truth on its own service.
    Camera {
        #[command(flatten)]
        scene: SceneArgs,
        /// Replay a folder of recorded frames (rgb/*.png, depth/*.png, intrinsics.json) instead.
        #[arg(long, value_name = "DIR", conflicts_with_all = ["scene", "scene_seed"])]
        recording: Option<PathBuf>,
        /// Render ideal frames, without the D415's depth noise and silhouette dropout.
        #[arg(long)]
        no_noise: bool,
    },
    /// The user: reads the scene's ground truth, says its query and answers the robot.
    User {
        #[command(flatten)]
        options: UserArgs,
    },
}

/// How the simulated user behaves.
#[derive(clap::Args)]
struct UserArgs {
    /// Seconds a person takes to answer.
    #[arg(long, default_value_t = 0.0)]
    answer_delay_s: f64,
    /// Say the query, then never answer (a person who walked away).
    #[arg(long)]
    mute: bool,
}

/// Where the fake FCI robot listens, and the disorder it puts into its state stream.
#[derive(clap::Args)]
struct FciArgs {
    /// Loopback address to serve on (a fake robot is never put on a lab's network).
    #[arg(long, default_value = "127.0.0.1")]
    bind: std::net::IpAddr,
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

/// How the fake arm runs.
#[derive(clap::Args)]
struct ArmArgs {
    /// The arm's URDF for the physics engine (default: the project's config/panda.urdf).
    #[arg(long, value_name = "FILE")]
    urdf: Option<PathBuf>,
    /// Step as soon as the controller has answered (waiting at most 250 ms under torque
    /// control, 1 ms otherwise), whatever
    /// `sim.arm_clock` says: evaluation runs faster than real time.
    #[arg(long)]
    lockstep: bool,
    /// Run on this CPU only (keep it off a real-time controller's core: on the robot the arm
    /// is not on the PC at all).
    #[arg(long, value_name = "N")]
    cpu: Option<usize>,
    /// Run under SCHED_FIFO at this priority (1..99), as a real robot's clock is never late
    /// for the PC's scheduler.
    #[arg(long, value_name = "P", value_parser = clap::value_parser!(u32).range(1..100))]
    realtime_priority: Option<u32>,
    /// Discard this many commands in a row, as if they came late (the last torques stay
    /// applied), once every `--drop-every` cycles: a starved controller on any machine.
    #[arg(long, value_name = "N", default_value_t = 0, requires = "drop_every")]
    drop_commands: u64,
    /// Cycles from one run of discarded commands to the next (at least `--drop-commands`).
    #[arg(long, value_name = "CYCLES", default_value_t = 0)]
    drop_every: u64,
    /// Push the TCP with a force (base frame, N) for CYCLES cycles from CYCLE cycles after the
    /// first command, as a person's hand would: CYCLE:CYCLES:FX,FY,FZ. May be given more than
    /// once.
    #[arg(long, value_name = "PUSH")]
    push: Vec<String>,
    #[command(flatten)]
    report: ReportArg,
}

/// Which scene the world holds.
#[derive(clap::Args)]
struct SceneArgs {
    /// Scene file (default: the embedded sim/scene.toml).
    #[arg(long)]
    scene: Option<PathBuf>,
    /// A random scene of 8-10 catalog objects from this seed, instead.
    #[arg(long, conflicts_with = "scene")]
    scene_seed: Option<u64>,
    /// The user means this object of the scene (index into its objects) instead.
    #[arg(long, requires = "query")]
    target: Option<usize>,
    /// ... and says this.
    #[arg(long, requires = "target")]
    query: Option<String>,
}

impl SceneArgs {
    fn load(&self) -> Result<Scene, ProcessError> {
        let scene = Scene::from_file_or_seed(self.scene.as_deref(), self.scene_seed);
        match (self.target, &self.query) {
            (Some(t), Some(q)) => scene.and_then(|s| s.with_intent(t, q)),
            _ => scene,
        }
        .map_err(|e| ProcessError::Other(e.to_string()))
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    exit_with(match &args.role {
        Role::Arm { scene, options } => scene
            .load()
            .and_then(|s| run_arm(&args.common, &s, options)),
        Role::FciRobot {
            scene,
            options,
            fci,
        } => scene
            .load()
            .and_then(|s| run_fci_robot(&args.common, &s, options, fci)),
        Role::Camera {
            recording: Some(dir),
            ..
        } => run_recording(&args.common, dir),
        Role::Camera {
            scene, no_noise, ..
        } => scene
            .load()
            .and_then(|s| run_camera(&args.common, &s, !no_noise)),
        Role::User { options } => run_user(&args.common, options),
    })
}

fn run_arm(common: &CommonArgs, scene: &Scene, options: &ArmArgs) -> Result<(), ProcessError> {
    let (p, arm) = start_arm("sim_arm", common, scene, options)?;
    let (arm, run) = sim::arm_run::run(&p, arm, p.config.sim.arm_clock)?;
    tracing::info!("latency {}", run.latency);
    options.report.write(&run.report(&arm))
}

fn run_fci_robot(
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
    let (p, arm) = start_arm("sim_fci_robot", common, scene, options)?;
    let bind = |port: u16, what: &str| {
        let e =
            |e: std::io::Error| ProcessError::Other(format!("{what} on {}:{port}: {e}", fci.bind));
        let tcp = std::net::TcpListener::bind((fci.bind, port)).map_err(e)?;
        let udp = std::net::UdpSocket::bind((fci.bind, 0)).map_err(e)?;
        Ok::<_, ProcessError>((tcp, udp))
    };
    let (robot_tcp, robot_udp) = bind(fci.robot_port, "the command service")?;
    let (gripper_tcp, gripper_udp) = bind(fci.gripper_port, "the hand's service")?;
    tracing::info!(
        robot = %robot_tcp.local_addr().map_err(other)?,
        gripper = %gripper_tcp.local_addr().map_err(other)?,
        "serving FCI v5 and the Franka Hand v3"
    );
    let robot = sim::fci::RobotService::new(robot_tcp, robot_udp).map_err(other)?;
    let gripper =
        sim::fci::gripper_service::GripperService::new(gripper_tcp, gripper_udp).map_err(other)?;
    let faults = sim::fci::StateFaults {
        duplicate_every: fci.duplicate_every,
        reorder_every: fci.reorder_every,
        corrupt_at: fci.corrupt_state_at,
        end_effector_kg: fci.end_effector_kg,
        misreport_loads: fci.misreport_loads,
    };
    let mut robot = robot;
    let mut gripper = gripper;
    robot.refuse_loads_after_first(fci.refuse_loads);
    if let Some(call) = &fci.stop_answering {
        let hang = sim::fci::RobotHang::named(call);
        let hand = sim::fci::gripper_service::hand_request_named(call);
        if hang.is_none() && hand.is_none() {
            return Err(ProcessError::Other(format!(
                "--stop-answering {call:?}: not a call of the robot or the hand"
            )));
        }
        robot.stop_answering_at(hang);
        gripper.stop_answering_at(hand);
    }
    let clock = p.config.sim.arm_clock;
    let (arm, run) = sim::fci::run(&p, arm, clock, robot, gripper, faults)?;
    tracing::info!("latency {}", run.arm.latency);
    options.report.write(&run.report(&arm))
}

fn other(e: impl std::fmt::Display) -> ProcessError {
    ProcessError::Other(e.to_string())
}

/// The process and its arm, with `options`' clock, CPU and priority applied.
fn start_arm(
    name: &'static str,
    common: &CommonArgs,
    scene: &Scene,
    options: &ArmArgs,
) -> Result<(Process, FakeArm), ProcessError> {
    let mut p = Process::start(name, common)?;
    if options.lockstep {
        p.config.sim.arm_clock = ArmClock::Lockstep;
    }
    let urdf = match &options.urdf {
        Some(file) => std::fs::read_to_string(file)
            .map_err(|e| ProcessError::Other(format!("{}: {e}", file.display())))?,
        None => robot_model::PANDA.urdf.to_string(),
    };
    if let Some(cpu) = options.cpu {
        node::realtime::pin_to_cpu(cpu)
            .map_err(|e| ProcessError::Other(format!("--cpu {cpu}: {e}")))?;
    }
    if let Some(p) = options.realtime_priority {
        node::realtime::set_fifo_priority(p)
            .map_err(|e| ProcessError::Other(format!("--realtime-priority {p}: {e}")))?;
    }
    let drops = sim::CommandDrops::new(options.drop_commands, options.drop_every)
        .map_err(|e| ProcessError::Other(e.to_string()))?;
    let pushes = options
        .push
        .iter()
        .map(|t| sim::TcpPush::parse(t))
        .collect::<Result<Vec<_>, _>>()
        .map_err(ProcessError::Other)?;
    let arm = FakeArm::new(&p.config, &urdf, scene)
        .and_then(|a| a.with_drops(drops).with_pushes(pushes))
        .map_err(|e| ProcessError::Other(e.to_string()))?;
    tracing::info!(engine = arm.engine().name(), clock = ?p.config.sim.arm_clock, "arm");
    Ok((p, arm))
}

/// Noisy frames rendered ahead and cycled: each frame's noise differs, none costs a render.
const NOISE_VARIANTS: u64 = 4;

fn run_camera(common: &CommonArgs, scene: &Scene, noisy: bool) -> Result<(), ProcessError> {
    let p = Process::start("sim_camera", common)?;
    let template = sim::frame_header(&p.config.camera);
    let frames = p.ipc.frame_publisher(template.payload_len())?;
    let truths = p.ipc.publisher::<SceneTruth>()?;
    let variants = if noisy { NOISE_VARIANTS } else { 1 };
    // `n` frames of `renderer`, each with its own noise from `first` on.
    let render = |renderer: &Renderer, first: u64, n: u64| -> Vec<Vec<u8>> {
        (first..first + n)
            .map(|k| {
                let noise = if noisy {
                    SensorNoise::d415(p.config.sim.seed.wrapping_mul(31).wrapping_add(k))
                } else {
                    SensorNoise::NONE
                };
                let mut image = vec![0; template.payload_len()];
                renderer.render(&template, &noise, &mut image, None);
                image
            })
            .collect()
    };
    let mut images = render(&Renderer::new(scene), 0, variants);
    let mut poses = p.ipc.subscriber::<ObjectPoses>()?;
    let mut shown: Vec<PlacedObject> = scene.placed();
    // Rendered once since the last move: the noise variants follow when the world is still.
    let mut single = false;
    let mut truth = scene.truth();
    truths.send(truth)?;
    let period = Duration::from_secs_f64(1.0 / p.config.camera.fps);
    p.ready();
    let mut seq = 0;
    while p.ipc.wait(period) {
        // The arm's world moved something: render it where it is now, once a frame while it
        // moves, with every noise variant again once it has stopped.
        let latest = poses.receive_latest()?;
        if let Some(now) = latest.filter(|now| sim::moved(&shown, now.objects())) {
            shown = now.objects().to_vec();
            images = render(&Renderer::with_poses(scene, &shown), seq, 1);
            single = true;
            truth = scene.truth_at(&shown);
            truths.send(truth)?;
        } else if single {
            images = render(&Renderer::with_poses(scene, &shown), seq, variants);
            single = false;
        }
        let image = &images[(seq % images.len() as u64) as usize];
        publish_frame(&frames, template, seq, image)?;
        // Late subscribers get the truth from the service's history; resend now and then for
        // those that missed it.
        if seq % 30 == 0 {
            truths.send(truth)?;
        }
        seq += 1;
    }
    tracing::info!(frames = seq, "stopped");
    Ok(())
}

fn publish_frame(
    frames: &node::ipc::FramePublisher,
    template: CameraFrameHeader,
    seq: u64,
    image: &[u8],
) -> Result<(), ProcessError> {
    let mut header = CameraFrameHeader {
        seq,
        capture_time_ns: monotonic_now_ns(),
        ..template
    };
    header.trail.stamps_ns[Stage::Captured as usize] = header.capture_time_ns;
    header.trail.stamp(Stage::FramePublished);
    frames.send_with(header, |payload| payload.copy_from_slice(image))?;
    Ok(())
}

fn run_recording(common: &CommonArgs, dir: &std::path::Path) -> Result<(), ProcessError> {
    let p = Process::start("sim_camera", common)?;
    let recording = Recording::open(dir).map_err(|e| ProcessError::Other(e.to_string()))?;
    let template = recording.intrinsics.header();
    let c = &p.config.camera;
    if (template.width, template.height) != (c.width_px, c.height_px) {
        return Err(ProcessError::Other(format!(
            "{}: the recording is {}x{}, the camera config {}x{}; set camera.width_px and \
             camera.height_px to the recording's",
            dir.display(),
            template.width,
            template.height,
            c.width_px,
            c.height_px
        )));
    }
    let frames = p.ipc.frame_publisher(template.payload_len())?;
    let period = Duration::from_secs_f64(1.0 / c.fps);
    let mut image = vec![0; template.payload_len()];
    p.ready();
    let (mut seq, mut skipped) = (0, 0u64);
    while p.ipc.wait(period) {
        let k = (seq % recording.frames.len() as u64) as usize;
        seq += 1;
        // A frame that cannot be read is reported and skipped; the replay goes on.
        if let Err(e) = recording.read(k, &mut image) {
            skipped += 1;
            tracing::error!("{e}");
            continue;
        }
        publish_frame(&frames, template, seq - 1, &image)?;
    }
    tracing::info!(frames = seq, skipped, replayed = %dir.display(), "stopped");
    Ok(())
}

fn run_user(common: &CommonArgs, options: &UserArgs) -> Result<(), ProcessError> {
    if !(options.answer_delay_s.is_finite() && options.answer_delay_s >= 0.0) {
        return Err(ProcessError::Other(format!(
            "--answer-delay-s {} must be a non-negative number",
            options.answer_delay_s
        )));
    }
    let delay_ns = (options.answer_delay_s * 1e9) as u64;
    let p = Process::start("sim_user", common)?;
    let queries = p.ipc.publisher::<Query>()?;
    let answers = p.ipc.publisher::<DialogueAnswer>()?;
    let mut questions = p.ipc.subscriber::<DialogueQuestion>()?;
    let mut groundings = p.ipc.subscriber::<GroundingResult>()?;
    let mut truths = p.ipc.subscriber::<SceneTruth>()?;
    let mut motions = p.ipc.subscriber::<MotionRequest>()?;
    let camera = PinholeCamera::of(&sim::frame_header(&p.config.camera));
    p.ready();
    // The user knows what it wants from the world's ground truth.
    let truth = loop {
        if let Some(t) = truths.receive_latest()? {
            break t;
        }
        if !p.ipc.wait(Duration::from_millis(5)) {
            return Ok(());
        }
    };
    let Some(target) = truth.target_object().copied() else {
        return Err(ProcessError::Other(
            "the scene's truth has no target".into(),
        ));
    };
    let centre = [
        target.position_in_base_m[0],
        target.position_in_base_m[1],
        target.position_in_base_m[2] + target.size_m[2] / 2.0,
    ];
    let location = camera
        .project(centre)
        .map(|[u, v]| {
            vocabulary::location_cell(
                u / f64::from(p.config.camera.width_px),
                v / f64::from(p.config.camera.height_px),
            )
        })
        .unwrap_or(4);
    let mut user = SimulatedUser::new(
        TargetTruth {
            color: usize::from(target.colors[0]),
            location,
            descriptions: sim::user::fresh_descriptions(&truth),
        },
        p.config.sim.user_reliability,
        p.config.sim.seed,
    )
    .describing(p.config.sim.user_description_rate);
    let mut query = Query {
        query_id: 1,
        text: truth.query,
        ..Default::default()
    };
    query.trail.stamp(Stage::Captured);
    queries.send(query)?;
    tracing::info!(
        query = truth.query.as_str(),
        target = %format!("{} {}", COLORS[usize::from(target.colors[0])], target.category.as_str()),
        "said"
    );
    let mut latest: Option<GroundingResult> = None;
    let mut pointed_at: Option<[f64; 3]> = None;
    // Answers being thought about: (due time, answer).
    let mut thinking: std::collections::VecDeque<(u64, DialogueAnswer)> = Default::default();
    while p.ipc.wait(Duration::from_millis(5)) {
        if let Some(g) = groundings.receive_latest()? {
            latest = Some(g);
        }
        // Where the arm points, in the base frame: a person looks at the arm, not at indices.
        while let Some(m) = motions.receive()? {
            if m.kind == MotionKind::PointAt as u8 {
                pointed_at = Some(m.target_in_base.translation_m);
            }
        }
        while let Some(question) = questions.receive()? {
            if question.kind() == Ok(QuestionKind::Inform) || options.mute {
                tracing::info!(said = question.text.as_str(), "heard");
                continue;
            }
            let target_index = match (question.kind(), pointed_at) {
                (Ok(QuestionKind::AskPoint), Some(p)) => {
                    let at_target = (p[0] - centre[0]).hypot(p[1] - centre[1]) < POINTED_AT_M;
                    at_target.then_some(question.pointed_object as usize)
                }
                _ => latest.as_ref().and_then(|g| nearest_object(g, centre)),
            };
            let answer = user.answer(&question, target_index);
            tracing::info!(
                question = question.text.as_str(),
                answer = answer.text.as_str(),
                "answers"
            );
            thinking.push_back((monotonic_now_ns() + delay_ns, answer));
        }
        while thinking
            .front()
            .is_some_and(|(due, _)| *due <= monotonic_now_ns())
        {
            if let Some((_, mut answer)) = thinking.pop_front() {
                // When the user answered: the next decision is timed from here.
                answer.trail.stamp(Stage::Asked);
                answers.send(answer)?;
            }
        }
    }
    tracing::info!(questions = %questions.gate(), "stopped");
    Ok(())
}

/// A pointing motion aimed within this of the target's centre (x-y, m) points at the target.
const POINTED_AT_M: f64 = 0.05;

/// Index of the grounded object whose centroid is nearest `p_in_base`, within 0.1 m.
fn nearest_object(g: &GroundingResult, p_in_base: [f64; 3]) -> Option<usize> {
    let distance = |c: [f64; 3]| {
        ((c[0] - p_in_base[0]).powi(2)
            + (c[1] - p_in_base[1]).powi(2)
            + (c[2] - p_in_base[2]).powi(2))
        .sqrt()
    };
    g.objects()
        .iter()
        .enumerate()
        .map(|(i, o)| (i, distance(o.centroid_in_base_m)))
        .filter(|(_, d)| *d < 0.1)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}
