//! The simulation processes: `sim arm`, `sim fci-robot`, `sim camera`, `sim user`
//! ([`sim::roles`]).

use clap::{Parser, Subcommand};
use node::process::{CommonArgs, exit_with};
use sim::roles::{SceneArgs, arm, camera, fci_robot, user};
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
        options: arm::ArmArgs,
    },
    /// The same fake Panda behind the Franka Control Interface (protocol version 5) and the
    /// Franka Hand's protocol (version 3), on loopback: what the controller's `fci` backend
    /// drives.
    FciRobot {
        #[command(flatten)]
        scene: SceneArgs,
        #[command(flatten)]
        options: arm::ArmArgs,
        #[command(flatten)]
        fci: fci_robot::FciArgs,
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
        options: user::UserArgs,
    },
}

fn main() -> ExitCode {
    let Args { common, role } = Args::parse();
    exit_with(match &role {
        Role::Arm { scene, options } => scene.load().and_then(|s| arm::run(&common, &s, options)),
        Role::FciRobot {
            scene,
            options,
            fci,
        } => scene
            .load()
            .and_then(|s| fci_robot::run(&common, &s, options, fci)),
        Role::Camera {
            recording: Some(dir),
            ..
        } => camera::replay(&common, dir),
        Role::Camera {
            scene, no_noise, ..
        } => scene
            .load()
            .and_then(|s| camera::run(&common, &s, !no_noise)),
        Role::User { options } => user::run(&common, options),
    })
}
