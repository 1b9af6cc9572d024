//! Which arm a launched run's controller drives: the fake arm over iceoryx2 (`sim arm`), or the
//! same world behind the Franka Control Interface (`sim fci-robot`), reached by the controller's
//! `fci` backend exactly as a Panda is. The fake robot serves on loopback ports picked free for
//! the run, so runs can overlap.

use std::net::TcpListener;

/// The controller's backend in a launched run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum ArmBackend {
    /// `sim arm` over iceoryx2.
    #[default]
    Shm,
    /// `sim fci-robot` over FCI v5 on loopback.
    Fci,
}

/// What a backend adds to the arm's and the controller's command lines.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct BackendArgs {
    /// Arguments for the arm process, after its role.
    pub arm: Vec<String>,
    /// Arguments for the controller.
    pub controller: Vec<String>,
}

impl ArmBackend {
    /// "shm" or "fci", as the command line names it.
    pub fn name(self) -> &'static str {
        match self {
            ArmBackend::Shm => "shm",
            ArmBackend::Fci => "fci",
        }
    }

    /// The arguments, with free loopback ports for a fake FCI robot.
    pub fn args(self) -> std::io::Result<BackendArgs> {
        Ok(match self {
            ArmBackend::Shm => BackendArgs {
                arm: Vec::new(),
                controller: vec!["--backend".into(), "shm".into()],
            },
            ArmBackend::Fci => {
                let (robot, gripper) = (free_port()?, free_port()?);
                BackendArgs {
                    arm: vec![
                        "--robot-port".into(),
                        robot.to_string(),
                        "--gripper-port".into(),
                        gripper.to_string(),
                    ],
                    controller: vec![
                        "--backend".into(),
                        "fci".into(),
                        "--robot".into(),
                        format!("127.0.0.1:{robot}"),
                        "--gripper".into(),
                        format!("127.0.0.1:{gripper}"),
                    ],
                }
            }
        })
    }
}

/// A loopback TCP port nothing listens on now (the kernel's pick; another process could take
/// it before the fake robot binds it, which then fails to start, loudly).
fn free_port() -> std::io::Result<u16> {
    Ok(TcpListener::bind("127.0.0.1:0")?.local_addr()?.port())
}
