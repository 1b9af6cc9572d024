//! The simulation processes: `sim arm`, `sim camera`, `sim user`.

use clap::{Parser, Subcommand};
use core::time::Duration;
use shm_types::pacer::Pacer;
use shm_types::process::{CommonArgs, Process, ProcessError, exit_with};
use shm_types::{
    ArmRecovery, ArmState, CameraFrameHeader, DialogueAnswer, DialogueQuestion, GripperCommand,
    GroundingResult, PinholeCamera, Query, QuestionKind, Stage, Text, TorqueCommand,
    monotonic_now_ns, vocabulary,
};
use sim::{FakeArm, Scene, SimulatedUser, TargetTruth};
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
        /// Scene whose objects the gripper can close on (default: the embedded sim/scene.toml).
        #[arg(long)]
        scene: Option<PathBuf>,
    },
    /// The RGB-D camera: publishes frames of the scene at the configured rate.
    Camera {
        /// Scene file (default: the embedded sim/scene.toml).
        #[arg(long)]
        scene: Option<PathBuf>,
    },
    /// The user: says the scene's query and answers the robot's questions.
    User {
        /// Scene file (default: the embedded sim/scene.toml).
        #[arg(long)]
        scene: Option<PathBuf>,
    },
}

fn main() -> ExitCode {
    let args = Args::parse();
    exit_with(match &args.role {
        Role::Arm { scene } => load_scene(scene).and_then(|s| run_arm(&args.common, &s)),
        Role::Camera { scene } => load_scene(scene).and_then(|s| run_camera(&args.common, &s)),
        Role::User { scene } => load_scene(scene).and_then(|s| run_user(&args.common, &s)),
    })
}

fn load_scene(file: &Option<PathBuf>) -> Result<Scene, ProcessError> {
    match file {
        Some(f) => sim::Catalog::builtin()
            .map_err(sim::SceneError::from)
            .and_then(|c| Scene::load(&c, f)),
        None => Scene::default_scene(),
    }
    .map_err(|e| ProcessError::Other(e.to_string()))
}

fn run_arm(common: &CommonArgs, scene: &Scene) -> Result<(), ProcessError> {
    let p = Process::start("sim_arm", common)?;
    let states = p.ipc.publisher::<ArmState>()?;
    let mut commands = p.ipc.subscriber::<TorqueCommand>()?;
    let mut gripper = p.ipc.subscriber::<GripperCommand>()?;
    let mut recovery = p.ipc.subscriber::<ArmRecovery>()?;
    let mut arm = FakeArm::new(&p.config)
        .map_err(|e| ProcessError::Other(format!("arm model: {e}")))?
        .with_objects(scene.graspable_objects())
        .with_table(0.0);
    let mut pacer = Pacer::new(igrasp_config::hardware::CONTROL_PERIOD_NS);
    let mut state = arm.state();
    let mut flags = 0;
    p.ready();
    for cycle in 0u64.. {
        state.published_ns = monotonic_now_ns();
        states.send(state)?;
        if state.error_flags != flags {
            flags = state.error_flags;
            tracing::warn!(flags = format!("{flags:#x}"), "reflex");
        }
        pacer.wait();
        if recovery.receive_latest()?.is_some() {
            tracing::info!("recovering from {:#x}", arm.flags());
            arm.recover();
        }
        if let Some(g) = gripper.receive_latest()? {
            arm.command_gripper(&g);
        }
        let command = commands.receive_latest()?;
        state = arm.step(command.as_ref());
        // Checking for SIGINT/SIGTERM costs a system call: do it every 10 ms.
        if cycle.is_multiple_of(10) && !p.ipc.wait(Duration::ZERO) {
            break;
        }
    }
    tracing::info!(cycles = state.seq, overruns = pacer.overruns(), commands = %commands.gate(), "stopped");
    Ok(())
}

fn run_camera(common: &CommonArgs, scene: &Scene) -> Result<(), ProcessError> {
    let p = Process::start("sim_camera", common)?;
    let template = sim::frame_header(&p.config.camera);
    let frames = p.ipc.frame_publisher(template.payload_len())?;
    // The scene is static: render once, copy into each frame's shared memory.
    let mut image = vec![0; template.payload_len()];
    sim::render(scene, &template, &mut image);
    let period = Duration::from_secs_f64(1.0 / p.config.camera.fps);
    p.ready();
    let mut seq = 0;
    while p.ipc.wait(period) {
        let mut header = CameraFrameHeader {
            seq,
            capture_time_ns: monotonic_now_ns(),
            ..template
        };
        header.trail.stamps_ns[Stage::Captured as usize] = header.capture_time_ns;
        header.trail.stamp(Stage::FramePublished);
        frames.send_with(header, |payload| payload.copy_from_slice(&image))?;
        seq += 1;
    }
    tracing::info!(frames = seq, "stopped");
    Ok(())
}

fn run_user(common: &CommonArgs, scene: &Scene) -> Result<(), ProcessError> {
    let p = Process::start("sim_user", common)?;
    let queries = p.ipc.publisher::<Query>()?;
    let answers = p.ipc.publisher::<DialogueAnswer>()?;
    let mut questions = p.ipc.subscriber::<DialogueQuestion>()?;
    let mut groundings = p.ipc.subscriber::<GroundingResult>()?;
    let camera = PinholeCamera::of(&sim::frame_header(&p.config.camera));
    let target = scene.target_object();
    let centre = target.centre().as_dvec3().to_array();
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
            color: target.color_index(),
            location,
        },
        p.config.sim.user_reliability,
        p.config.sim.seed,
    );
    let mut query = Query {
        query_id: 1,
        text: Text::new(&scene.query),
        ..Default::default()
    };
    query.trail.stamp(Stage::Captured);
    queries.send(query)?;
    tracing::info!(query = %scene.query, target = %format!("{} {}", target.color(), target.entry.name), "said");
    p.ready();
    let mut latest: Option<GroundingResult> = None;
    while p.ipc.wait(Duration::from_millis(5)) {
        if let Some(g) = groundings.receive_latest()? {
            latest = Some(g);
        }
        while let Some(question) = questions.receive()? {
            if question.kind() == Ok(QuestionKind::Inform) {
                tracing::info!(said = question.text.as_str(), "heard");
                continue;
            }
            let target_index = latest.as_ref().and_then(|g| nearest_object(g, centre));
            let answer = user.answer(&question, target_index);
            tracing::info!(
                question = question.text.as_str(),
                answer = answer.text.as_str(),
                "answered"
            );
            answers.send(answer)?;
        }
    }
    tracing::info!(questions = %questions.gate(), "stopped");
    Ok(())
}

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
