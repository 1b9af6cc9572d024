//! The `sim` binary's processes, one module a role: [`arm`] (the fake Panda over iceoryx2),
//! [`fci_robot`] (the same world behind the Franka Control Interface), [`camera`] (rendered or
//! recorded RGB-D frames and the world's truth) and [`user`] (the simulated user). Each opens
//! its services, runs the library's stages in its loop, and shuts down.

pub mod arm;
pub mod camera;
pub mod fci_robot;
pub mod user;

use crate::Scene;
use node::process::ProcessError;
use std::path::PathBuf;

/// Which scene the world holds.
#[derive(clap::Args)]
pub struct SceneArgs {
    /// Scene file (default: the embedded sim/scene.toml).
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// A random scene of 8-10 catalog objects from this seed, instead.
    #[arg(long, conflicts_with = "scene")]
    pub scene_seed: Option<u64>,
    /// The user means this object of the scene (index into its objects) instead.
    #[arg(long, requires = "query")]
    pub target: Option<usize>,
    /// ... and says this.
    #[arg(long, requires = "target")]
    pub query: Option<String>,
}

impl SceneArgs {
    /// The scene the arguments name.
    pub fn load(&self) -> Result<Scene, ProcessError> {
        let scene = Scene::from_file_or_seed(self.scene.as_deref(), self.scene_seed);
        match (self.target, &self.query) {
            (Some(t), Some(q)) => scene.and_then(|s| s.with_intent(t, q)),
            _ => scene,
        }
        .map_err(other)
    }
}

/// A process error saying `e`.
fn other(e: impl std::fmt::Display) -> ProcessError {
    ProcessError::Other(e.to_string())
}
