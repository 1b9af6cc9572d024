//! The operator's side of a hardware-in-the-loop run: sends motion requests to the controller
//! over its services, waits for their outcome, and measures what the arm did (TCP error at the
//! pointing pose, how far a grasped object rose).

use crate::interrupt::Interrupt;
use controller::motion::POINT_HEIGHT_M;
use node::ipc::{Ipc, IpcError, Publisher, Subscriber};
use robot_model::DOF;
use shm_types::{
    ControllerMode, ControllerState, FailureReason, GroundingResult, MotionKind, MotionRequest,
    MotionState, MotionStatus, ObjectPoses, Pose, monotonic_now_ns,
};
use sim::Scene;
use sim::truth_grasp::truth_grounding;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// How long the controller may take to be holding after start.
const READY_TIMEOUT: Duration = Duration::from_secs(30);
/// How long one motion may take.
const MOTION_TIMEOUT: Duration = Duration::from_secs(60);
/// How long a pointing pose is held and watched, s.
pub const HOLD: Duration = Duration::from_millis(200);
/// Robot time after "done" from which the held pose is measured, ms of arm cycles.
pub const SETTLE_CYCLES: u64 = 50;

/// Why the run could not go on.
#[derive(Debug, thiserror::Error)]
pub enum DriveError {
    /// IPC failed.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The controller never came up holding (or faulted).
    #[error("the controller was neither holding nor in a fault within {0:?}")]
    NotReady(Duration),
    /// A motion got no final status.
    #[error("request {0}: no final status within {1:?}")]
    NoStatus(u64, Duration),
    /// A process of the run died.
    #[error("a process of the run stopped")]
    ProcessDied,
    /// A signal stopped the run (the processes may have had it too).
    #[error("interrupted by a signal")]
    Interrupted,
}

/// The outcome of one motion.
#[derive(Debug, Clone, Copy)]
pub struct Outcome {
    /// The final status.
    pub status: MotionStatus,
    /// The newest controller state after it.
    pub after: ControllerState,
}

impl Outcome {
    /// Whether the motion ended done.
    pub fn done(&self) -> bool {
        self.status.state() == Ok(MotionState::Done)
    }

    /// Whether the controller refused to plan it (the way is blocked or out of reach): the arm
    /// did not move.
    pub fn refused(&self) -> bool {
        matches!(
            self.status.reason(),
            Ok(FailureReason::Collision | FailureReason::Unreachable | FailureReason::Workspace)
        )
    }

    /// Why it failed, in words.
    pub fn why(&self) -> String {
        match self.status.reason() {
            Ok(FailureReason::None) => "done".into(),
            Ok(r) => format!("{r:?}: {}", self.status.detail.as_str()),
            Err(_) => self.status.detail.as_str().into(),
        }
    }
}

/// The driver's services.
pub struct Driver<'a> {
    ipc: &'a Ipc,
    requests: Publisher<MotionRequest>,
    obstacles: Publisher<GroundingResult>,
    /// The world, whose objects the controller's collision check is to see where they are.
    scene: &'a Scene,
    /// The object the last grasp took, until the next motion.
    held: Option<u32>,
    statuses: Subscriber<MotionStatus>,
    states: Subscriber<ControllerState>,
    poses: Subscriber<ObjectPoses>,
    newest: ControllerState,
    newest_poses: Option<ObjectPoses>,
    /// Set by the supervisor when a process dies.
    died: &'a AtomicBool,
    /// The run's signals.
    interrupt: &'a Interrupt,
    /// The configured camera pose the obstacles are said to be placed with.
    camera_in_base: Pose,
    next_id: u64,
}

impl<'a> Driver<'a> {
    /// Opens the services and waits for the controller to hold the arm.
    /// `scene`'s objects, where the arm's world has them, are what the controller is told to
    /// keep clear of (no perception runs here).
    pub fn connect(
        ipc: &'a Ipc,
        died: &'a AtomicBool,
        interrupt: &'a Interrupt,
        scene: &'a Scene,
        camera_in_base: Pose,
    ) -> Result<Self, DriveError> {
        let mut d = Self {
            ipc,
            requests: ipc.publisher()?,
            obstacles: ipc.publisher()?,
            scene,
            held: None,
            statuses: ipc.subscriber()?,
            states: ipc.subscriber()?,
            poses: ipc.subscriber()?,
            newest: ControllerState::default(),
            newest_poses: None,
            died,
            interrupt,
            camera_in_base,
            next_id: monotonic_now_ns(),
        };
        let deadline = Instant::now() + READY_TIMEOUT;
        // A controller that faulted (or was stopped) before the first motion is ready too:
        // every motion then fails saying why, which the run reports.
        let ready = |s: &ControllerState| {
            s.arm_seq > 0
                && matches!(
                    s.mode(),
                    Ok(ControllerMode::Holding | ControllerMode::Fault | ControllerMode::Stopped)
                )
        };
        while !ready(&d.newest) {
            if Instant::now() > deadline {
                return Err(DriveError::NotReady(READY_TIMEOUT));
            }
            d.pump(Duration::from_millis(5))?;
        }
        Ok(d)
    }

    /// Takes in what arrived, after waiting `wait` at most.
    fn pump(&mut self, wait: Duration) -> Result<(), DriveError> {
        let died = self.died.load(Ordering::Relaxed) || !self.ipc.wait(wait);
        // A Ctrl-C reaches the run's processes too: their end is the signal's, not a failure.
        if died && self.interrupt.requested() {
            return Err(DriveError::Interrupted);
        }
        if died {
            return Err(DriveError::ProcessDied);
        }
        while let Some(s) = self.states.receive()? {
            self.newest = s;
        }
        if let Some(p) = self.poses.receive_latest()? {
            self.newest_poses = Some(p);
        }
        Ok(())
    }

    /// The newest controller state.
    pub fn state(&self) -> &ControllerState {
        &self.newest
    }

    /// The newest object poses from the arm's world, waiting for a first one if need be.
    pub fn poses(&mut self) -> Result<Option<ObjectPoses>, DriveError> {
        let deadline = Instant::now() + Duration::from_millis(500);
        while self.newest_poses.is_none() && Instant::now() < deadline {
            self.pump(Duration::from_millis(5))?;
        }
        Ok(self.newest_poses)
    }

    /// Sends `kind` to `target` and waits for its final status.
    pub fn execute(
        &mut self,
        kind: MotionKind,
        target: Pose,
        width_m: f64,
        object_id: u64,
    ) -> Result<Outcome, DriveError> {
        self.next_id += 1;
        let request_id = self.next_id;
        let placed = match self.newest_poses {
            Some(p) => p.objects().to_vec(),
            None => self.scene.placed(),
        };
        let mut obstacles = truth_grounding(&self.scene.truth_at(&placed), self.camera_in_base);
        // What the hand holds moves with it: not an obstacle to it. (A grasp opens the hand
        // first: the object falls, and the next plan sees it where it lands.)
        if let Some(held) = self.held.take() {
            let n = obstacles.n_objects as usize;
            if let Some(k) = obstacles.objects[..n]
                .iter()
                .position(|o| o.id == u64::from(held))
            {
                obstacles.objects.copy_within(k + 1..n, k);
                obstacles.n_objects -= 1;
            }
        }
        self.obstacles.send_with(|g| *g = obstacles)?;
        self.requests.send(MotionRequest {
            request_id,
            object_id,
            target_in_base: target,
            gripper_width_m: width_m,
            grasp_force_n: 40.0,
            speed_fraction: 0.5,
            kind: kind as u8,
            ..Default::default()
        })?;
        let deadline = Instant::now() + MOTION_TIMEOUT;
        loop {
            while let Some(s) = self.statuses.receive()? {
                if s.request_id == request_id && s.state() != Ok(MotionState::Running) {
                    // The state that follows the status, not one from before it.
                    let stamp = s.stamp_ns;
                    while self.newest.stamp_ns < stamp {
                        if Instant::now() > deadline {
                            return Err(DriveError::NoStatus(request_id, MOTION_TIMEOUT));
                        }
                        self.pump(Duration::from_millis(2))?;
                    }
                    let outcome = Outcome {
                        status: s,
                        after: self.newest,
                    };
                    if kind == MotionKind::Grasp && outcome.done() {
                        self.held = u32::try_from(object_id).ok();
                    }
                    return Ok(outcome);
                }
            }
            if Instant::now() > deadline {
                return Err(DriveError::NoStatus(request_id, MOTION_TIMEOUT));
            }
            self.pump(Duration::from_millis(2))?;
        }
    }

    /// Points at `at` (base frame, m) and holds for [`HOLD`]: the outcome, the TCP distance
    /// from the pointing pose when the motion was reported done, m, and the largest one while
    /// holding from [`SETTLE_CYCLES`] after that on, m.
    pub fn point(&mut self, at: [f64; 3]) -> Result<(Outcome, f64, f64), DriveError> {
        let target = Pose {
            translation_m: at,
            ..Pose::IDENTITY
        };
        let outcome = self.execute(MotionKind::PointAt, target, 0.0, 0)?;
        let goal = [at[0], at[1], at[2] + POINT_HEIGHT_M];
        let error = |s: &ControllerState| {
            (0..3)
                .map(|i| (s.tcp_in_base_m[i] - goal[i]).powi(2))
                .sum::<f64>()
                .sqrt()
        };
        let at_done = error(&outcome.after);
        let (start, mut worst) = (self.newest.arm_seq, 0.0f64);
        let end = Instant::now() + HOLD;
        while Instant::now() < end {
            self.pump(Duration::from_millis(5))?;
            // Robot time: a motion is done within 0.003 rad per joint, and converges after.
            if self.newest.arm_seq >= start + SETTLE_CYCLES {
                worst = worst.max(error(&self.newest));
            }
        }
        Ok((outcome, at_done, worst))
    }

    /// Leaves a fault (a no-op request when there is none).
    pub fn recover(&mut self) -> Result<Outcome, DriveError> {
        self.execute(MotionKind::Recover, Pose::IDENTITY, 0.0, 0)
    }

    /// The arm's joint positions now, rad.
    pub fn q(&self) -> [f64; DOF] {
        self.newest.q_rad
    }
}
