//! Motion planning off the control path: a thread turns motion requests into [`Motion`]s (IK
//! and path sampling allocate and take milliseconds) and drops retired ones, talking to the
//! 1 kHz loop through bounded, preallocated channels.

use crate::state_machine::Motion;
use crate::model::{ArmChain, DOF, IkConfig, ModelError, panda};
use crate::motion::{CartesianLimits, JointLimits, PlanError, TaskPlanner};
use crossbeam_channel::{Receiver, Sender, TrySendError, bounded};
use igrasp_config::Config;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use shm_types::{FailureReason, MotionKind, MotionRequest};

/// Work for the planning thread.
enum Job {
    Plan {
        request: MotionRequest,
        q: [f64; DOF],
    },
    Drop(Motion),
}

/// A plan that could not be made.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanFailure {
    /// The request.
    pub request_id: u64,
    /// Why, as a wire code.
    pub reason: FailureReason,
    /// Detail for the status message.
    pub detail: String,
}

/// Why the planning thread did not start.
#[derive(Debug, thiserror::Error)]
pub enum PlanningError {
    /// The arm model did not load.
    #[error("arm model: {0}")]
    Model(#[from] ModelError),
    /// The OS refused the thread.
    #[error("cannot start the planning thread: {0}")]
    Thread(#[from] std::io::Error),
}

/// The planning thread's handle.
pub struct Planning {
    jobs: Sender<Job>,
    results: Receiver<Result<Motion, PlanFailure>>,
}

/// Plans one request from configuration `q` (rad).
pub fn plan(
    chain: &ArmChain,
    config: &Config,
    request: &MotionRequest,
    q: &[f64; DOF],
) -> Result<Motion, PlanFailure> {
    let fail = |reason, detail: String| PlanFailure {
        request_id: request.request_id,
        reason,
        detail,
    };
    let fraction = request.speed_fraction;
    let planner = TaskPlanner {
        chain,
        joints: JointLimits::from_config(&config.robot, fraction),
        cartesian: CartesianLimits::panda(fraction),
        home: config.robot.home_q_rad,
        dt_s: igrasp_config::hardware::CONTROL_PERIOD_NS as f64 * 1e-9,
        ik: IkConfig::default(),
    };
    let t = request.target_in_base;
    let [x, y, z, w] = t.rotation_xyzw;
    let pose = Isometry3::from_parts(
        Translation3::from(Vector3::from(t.translation_m)),
        UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
    );
    let task = match request.kind() {
        Ok(MotionKind::PointAt) => planner.point_at(q, Vector3::from(t.translation_m)),
        Ok(MotionKind::Grasp) => {
            planner.grasp(q, &pose, request.gripper_width_m, request.grasp_force_n)
        }
        Ok(MotionKind::GoHome) => planner.move_to(q, &config.robot.home_q_rad),
        Ok(MotionKind::Stop | MotionKind::Recover) | Err(_) => {
            return Err(fail(FailureReason::Rejected, "not a motion to plan".into()));
        }
    };
    let task = task.map_err(|e| match e {
        PlanError::Unreachable(_) => fail(FailureReason::Unreachable, e.to_string()),
        _ => fail(FailureReason::LimitViolation, e.to_string()),
    })?;
    Ok(Motion {
        request_id: request.request_id,
        task,
        trail: request.trail,
    })
}

impl Planning {
    /// Starts the planning thread.
    pub fn spawn(config: &Config) -> Result<Self, PlanningError> {
        let chain = panda()?;
        let config = config.clone();
        let (jobs, job_rx) = bounded::<Job>(8);
        let (result_tx, results) = bounded(8);
        std::thread::Builder::new()
            .name("motion-planning".into())
            .spawn(move || {
                for job in job_rx {
                    match job {
                        Job::Plan { request, q } => {
                            if result_tx.send(plan(&chain, &config, &request, &q)).is_err() {
                                return;
                            }
                        }
                        Job::Drop(motion) => drop(motion),
                    }
                }
            })?;
        Ok(Self { jobs, results })
    }

    /// Queues a plan of `request` from `q`; false when the queue is full.
    pub fn submit(&self, request: MotionRequest, q: [f64; DOF]) -> bool {
        !matches!(
            self.jobs.try_send(Job::Plan { request, q }),
            Err(TrySendError::Full(_) | TrySendError::Disconnected(_))
        )
    }

    /// Hands a finished or preempted motion to the thread to free. When the queue is full the
    /// motion comes back, to be handed over again later (never blocks, never leaks).
    pub fn retire(&self, motion: Motion) -> Option<Motion> {
        match self.jobs.try_send(Job::Drop(motion)) {
            Err(TrySendError::Full(Job::Drop(m)) | TrySendError::Disconnected(Job::Drop(m))) => {
                Some(m)
            }
            _ => None,
        }
    }

    /// A finished plan, if one is ready.
    pub fn poll(&self) -> Option<Result<Motion, PlanFailure>> {
        self.results.try_recv().ok()
    }
}
