//! Motion planning off the control path: a thread turns motion requests into [`Motion`]s (IK,
//! path sampling and collision checks allocate and take milliseconds) and hands them back
//! through bounded channels, tagged with the cancellation epoch they were asked in.
//!
//! Every plan is checked before it runs: the request's speed is capped for human interaction,
//! every move is slowed until the TCP stays below the configured speed, no joint may sweep more
//! than the configured bound in one move (IK stays on the arm's branch), and the whole motion is
//! collision-checked against the table, the arm itself, the scene's other objects and the
//! workspace box.

use crate::collision::{CollisionChecker, Contact, HeldObject, Obstacle};
use crate::motion::{CartesianLimits, JointLimits, PlanError, Segment, Task, TaskPlanner};
use crate::state_machine::Motion;
use crossbeam_channel::{Receiver, Sender, TryRecvError, TrySendError, bounded};
use igrasp_config::Config;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use robot_model::{ArmChain, DOF, IkConfig, ModelError, PANDA};
use shm_types::{FailureReason, MotionKind, MotionRequest};

/// Work for the planning thread.
struct Job {
    request: MotionRequest,
    q: [f64; DOF],
    epoch: u64,
    world: PlanWorld,
}

/// What a plan keeps clear of: the scene's objects and the object in the hand.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlanWorld {
    /// The latest grounding's objects, base frame.
    pub obstacles: Vec<Obstacle>,
    /// The object in the hand, carried with it.
    pub held: Option<HeldObject>,
}

/// Perception sees a held object in the hand: an obstacle whose centre lies within the held box
/// grown by this on every side, m, is that object, no obstacle of its own.
pub const HELD_MATCH_M: f64 = 0.01;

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

/// Why the planning thread cannot take or return work.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum PlanningUnavailable {
    /// Its queue is full.
    #[error("the planning queue is full")]
    Busy,
    /// It has died.
    #[error("the planning thread has stopped")]
    Gone,
}

/// A finished plan and the epoch it was asked in.
pub type PlanResult = (u64, Result<Motion, PlanFailure>);

/// Everything a plan is made with.
pub struct MotionPlanner {
    chain: ArmChain,
    checker: CollisionChecker,
    config: Config,
}

/// TCP speeds are measured at this many instants of a joint move.
const SPEED_SAMPLES: usize = 64;

impl MotionPlanner {
    /// The project's Panda in the configured workspace.
    pub fn new(config: &Config) -> Result<Self, ModelError> {
        let chain = PANDA.chain()?;
        let checker = CollisionChecker::new(&chain, PANDA.urdf, &config.workspace)?;
        Ok(Self {
            chain,
            checker,
            config: config.clone(),
        })
    }

    /// The collision checker.
    pub fn checker(&self) -> &CollisionChecker {
        &self.checker
    }

    /// Plans `request` from configuration `q` (rad, at rest), keeping clear of `obstacles`
    /// (the object a grasp is for among them: it is spared from the approach on).
    ///
    /// A parallel gripper takes an object the same turned half a turn about its approach axis:
    /// a grasp is planned both ways and the one that turns the joints least is kept (the other
    /// may be past joint 7's range or on another branch).
    pub fn plan(
        &self,
        request: &MotionRequest,
        q: &[f64; DOF],
        obstacles: &[Obstacle],
    ) -> Result<Motion, PlanFailure> {
        let world = PlanWorld {
            obstacles: obstacles.to_vec(),
            held: None,
        };
        self.plan_in(request, q, &world)
    }

    /// [`MotionPlanner::plan`] in `world`: the object in the hand, carried until a grasp lets
    /// go of it, is checked on every motion (what perception sees of it in the hand is no
    /// obstacle).
    pub fn plan_in(
        &self,
        request: &MotionRequest,
        q: &[f64; DOF],
        world: &PlanWorld,
    ) -> Result<Motion, PlanFailure> {
        let tcp = self.chain.forward(q).tcp;
        let seen_in_hand = |o: &Obstacle| {
            world.held.as_ref().is_some_and(|h| {
                let in_box = (tcp * h.in_tcp)
                    .inverse_transform_point(&nalgebra::Point3::from(o.centre_in_base_m));
                let inside = (0..3).all(|i| in_box[i].abs() <= 0.5 * h.extent_m[i] + HELD_MATCH_M);
                o.id == h.id || inside
            })
        };
        let obstacles: Vec<Obstacle> = world
            .obstacles
            .iter()
            .filter(|o| !seen_in_hand(o))
            .copied()
            .collect();
        let obstacles = &obstacles[..];
        let held = world.held.as_ref();
        let t = request.target_in_base;
        let [x, y, z, w] = t.rotation_xyzw;
        let pose = Isometry3::from_parts(
            Translation3::from(Vector3::from(t.translation_m)),
            UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
        );
        let mut candidates = vec![self.plan_pose(request, &pose, q, obstacles, held)];
        if request.kind() == Ok(MotionKind::Grasp) {
            let turned =
                pose * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI);
            candidates.push(self.plan_pose(request, &turned, q, obstacles, held));
        }
        let sweep = |m: &Motion| -> f64 {
            m.task
                .segments()
                .iter()
                .map(|s| joint_turns(s).map(|(_, d)| d).fold(0.0, f64::max))
                .sum()
        };
        let best = candidates
            .iter()
            .enumerate()
            .filter_map(|(k, c)| c.as_ref().ok().map(|m| (k, sweep(m))))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map_or(0, |(k, _)| k);
        candidates.swap_remove(best)
    }

    /// Plans `request` with its target at `pose` (base frame).
    fn plan_pose(
        &self,
        request: &MotionRequest,
        pose: &Isometry3<f64>,
        q: &[f64; DOF],
        obstacles: &[Obstacle],
        held: Option<&HeldObject>,
    ) -> Result<Motion, PlanFailure> {
        let fail = |reason, detail: String| PlanFailure {
            request_id: request.request_id,
            reason,
            detail,
        };
        let c = &self.config.controller;
        if request.kind() == Ok(MotionKind::Grasp) && request.grasp_force_n > c.max_grasp_force_n {
            return Err(fail(
                FailureReason::Rejected,
                format!(
                    "grasp force {} N is above [controller] max_grasp_force_n = {} N: refused, \
                     not clamped",
                    request.grasp_force_n, c.max_grasp_force_n
                ),
            ));
        }
        let fraction = request.speed_fraction.min(c.max_speed_fraction);
        let mut cartesian = CartesianLimits::panda(fraction);
        cartesian.velocity_m_per_s = cartesian.velocity_m_per_s.min(c.max_tcp_speed_m_per_s);
        let planner = TaskPlanner {
            chain: &self.chain,
            joints: JointLimits::from_config(&self.config.robot, fraction),
            cartesian,
            home: self.config.robot.home_q_rad,
            dt_s: PANDA.interface.control_period_ns as f64 * 1e-9,
            ik: IkConfig::default(),
        };
        let t = request.target_in_base;
        let task = match request.kind() {
            Ok(MotionKind::PointAt) => planner.point_at(q, Vector3::from(t.translation_m)),
            Ok(MotionKind::Grasp) => {
                planner.grasp(q, pose, request.gripper_width_m, request.grasp_force_n)
            }
            Ok(MotionKind::GoHome) => planner.move_to(q, &self.config.robot.home_q_rad),
            Ok(MotionKind::Stop | MotionKind::Recover | MotionKind::Resume) | Err(_) => {
                return Err(fail(FailureReason::Rejected, "not a motion to plan".into()));
            }
        };
        let task = task.map_err(|e| match e {
            PlanError::Unreachable(_) => fail(FailureReason::Unreachable, e.to_string()),
            _ => fail(FailureReason::LimitViolation, e.to_string()),
        })?;
        if let Some((segment, joint, sweep)) = self.widest_sweep(&task) {
            return Err(fail(
                FailureReason::Unreachable,
                format!(
                    "segment {segment}: joint {joint} would turn {sweep:.2} rad in one move (bound {} rad): the solution is on another arm branch",
                    c.max_joint_sweep_rad
                ),
            ));
        }
        let task = self.cap_tcp_speed(task);
        let grasped = (request.kind() == Ok(MotionKind::Grasp)).then_some(request.object_id);
        self.checker
            .check_task(&task, obstacles, grasped, held)
            .map_err(|(segment, contact)| {
                let reason = match contact {
                    Contact::Workspace { .. } | Contact::LinkOutside { .. } => {
                        FailureReason::Workspace
                    }
                    _ => FailureReason::Collision,
                };
                fail(reason, format!("segment {segment}: {contact}"))
            })?;
        Ok(Motion {
            request_id: request.request_id,
            task,
            trail: request.trail,
        })
    }

    /// The first joint move that turns a joint further than allowed: (segment, joint 1-based,
    /// rad).
    fn widest_sweep(&self, task: &Task) -> Option<(usize, usize, f64)> {
        let bound = self.config.controller.max_joint_sweep_rad;
        task.segments().iter().enumerate().find_map(|(k, s)| {
            joint_turns(s)
                .find(|(_, d)| *d > bound)
                .map(|(i, d)| (k, i + 1, d))
        })
    }

    /// Slows every joint move until the TCP stays below the configured speed.
    fn cap_tcp_speed(&self, task: Task) -> Task {
        let cap = self.config.controller.max_tcp_speed_m_per_s;
        let segments = task
            .segments()
            .iter()
            .map(|s| match s {
                Segment::Joint(j) => {
                    let speed = self.peak_tcp_speed(j);
                    if speed > cap {
                        Segment::Joint(j.slowed_to(j.duration_s() * speed / cap))
                    } else {
                        s.clone()
                    }
                }
                other => other.clone(),
            })
            .collect();
        Task::new(segments)
    }

    fn peak_tcp_speed(&self, j: &crate::motion::JointTrajectory) -> f64 {
        (0..=SPEED_SAMPLES)
            .map(|k| {
                let s = j.sample(j.duration_s() * k as f64 / SPEED_SAMPLES as f64);
                let frames = self.chain.forward(&s.q);
                let jac = self.chain.jacobian(&frames);
                let dq = nalgebra::SVector::<f64, DOF>::from(s.dq);
                (jac * dq).fixed_rows::<3>(0).norm()
            })
            .fold(0.0, f64::max)
    }
}

/// How far each joint (0-based) turns over `segment`, rad.
fn joint_turns(segment: &Segment) -> impl Iterator<Item = (usize, f64)> {
    let (a, b) = (segment.start(), segment.goal());
    (0..DOF).map(move |i| (i, (b[i] - a[i]).abs()))
}

/// The planning thread's handle.
pub struct Planning {
    jobs: Sender<Job>,
    results: Receiver<PlanResult>,
}

impl Planning {
    /// Starts the planning thread.
    pub fn spawn(config: &Config) -> Result<Self, PlanningError> {
        let planner = MotionPlanner::new(config)?;
        let (jobs, job_rx) = bounded::<Job>(8);
        let (result_tx, results) = bounded(8);
        std::thread::Builder::new()
            .name("motion-planning".into())
            .spawn(move || {
                for job in job_rx {
                    let result = planner.plan_in(&job.request, &job.q, &job.world);
                    if result_tx.send((job.epoch, result)).is_err() {
                        return;
                    }
                }
            })?;
        Ok(Self { jobs, results })
    }

    /// Queues a plan of `request` from `q` in cancellation `epoch`.
    pub fn submit(
        &self,
        request: MotionRequest,
        q: [f64; DOF],
        epoch: u64,
        world: PlanWorld,
    ) -> Result<(), PlanningUnavailable> {
        let job = Job {
            request,
            q,
            epoch,
            world,
        };
        match self.jobs.try_send(job) {
            Ok(()) => Ok(()),
            Err(TrySendError::Full(_)) => Err(PlanningUnavailable::Busy),
            Err(TrySendError::Disconnected(_)) => Err(PlanningUnavailable::Gone),
        }
    }

    /// A finished plan, if one is ready; an error once the planning thread has died.
    pub fn poll(&self) -> Result<Option<PlanResult>, PlanningUnavailable> {
        match self.results.try_recv() {
            Ok(r) => Ok(Some(r)),
            Err(TryRecvError::Empty) => Ok(None),
            Err(TryRecvError::Disconnected) => Err(PlanningUnavailable::Gone),
        }
    }
}
