//! Profiles: which processes a run starts, in start order.

use crate::arm_backend::ArmBackend;

/// One process of a profile.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ProcessSpec {
    /// Name used in log prefixes and reports.
    pub name: &'static str,
    /// Executable, looked up beside the launcher.
    pub binary: &'static str,
    /// Arguments before the common ones.
    pub args: &'static [&'static str],
    /// Scheduling niceness (0 normal, up to 19 lowest). The camera and perception burst for
    /// tens of milliseconds a frame; niced, they never starve the 1 kHz pair of a core, as a
    /// deployment's real-time priorities would ensure.
    pub nice: i32,
}

const fn spec(
    name: &'static str,
    binary: &'static str,
    args: &'static [&'static str],
    nice: i32,
) -> ProcessSpec {
    ProcessSpec {
        name,
        binary,
        args,
        nice,
    }
}

const ARM: ProcessSpec = spec("arm", "sim", &["arm"], 0);
/// The arm behind FCI: the same name, so a run's arm arguments reach it.
const FCI_ROBOT: ProcessSpec = spec("arm", "sim", &["fci-robot"], 0);
const CONTROLLER: ProcessSpec = spec("controller", "controller", &[], 0);
const CAMERA: ProcessSpec = spec("camera", "sim", &["camera"], 10);
const PERCEPTION: ProcessSpec = spec("perception", "perception_proc", &[], 10);
const PLANNER: ProcessSpec = spec("planner", "planner_proc", &[], 0);
const USER: ProcessSpec = spec("user", "sim", &["user"], 0);

/// A named set of processes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Profile {
    /// Everything simulated: fake arm, synthetic camera, simulated user, and the real
    /// perception, planner and controller.
    Demo,
    /// Hardware in the loop: the controller against the fake arm process.
    Hil,
}

impl Profile {
    /// The processes, in start order (producers of a stream before its consumers, but for the
    /// hardware-in-the-loop profile); they stop in the reverse order.
    pub fn processes(self) -> &'static [ProcessSpec] {
        self.processes_on(ArmBackend::Shm)
    }

    /// The processes, with the arm of `backend`.
    pub fn processes_on(self, backend: ArmBackend) -> &'static [ProcessSpec] {
        match (self, backend) {
            (Profile::Demo, ArmBackend::Fci) => {
                &[FCI_ROBOT, CONTROLLER, CAMERA, PERCEPTION, PLANNER, USER]
            }
            (Profile::Hil, ArmBackend::Fci) => &[CONTROLLER, FCI_ROBOT],
            (profile, ArmBackend::Shm) => profile.shm_processes(),
        }
    }

    fn shm_processes(self) -> &'static [ProcessSpec] {
        match self {
            Profile::Demo => &[ARM, CONTROLLER, CAMERA, PERCEPTION, PLANNER, USER],
            // The controller first: it then stops after the arm, so the arm's counts end with
            // a live controller (no lost commands or reflex at shutdown).
            Profile::Hil => &[CONTROLLER, ARM],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_within_a_profile() {
        for profile in [Profile::Demo, Profile::Hil] {
            let mut names: Vec<_> = profile.processes().iter().map(|p| p.name).collect();
            names.sort_unstable();
            names.dedup();
            assert_eq!(names.len(), profile.processes().len());
        }
    }
}
