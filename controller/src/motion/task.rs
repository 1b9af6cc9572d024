//! Robot tasks built from motion segments: pointing at an object and grasping it.
//!
//! `point_at(centre)`: TCP 0.15 m above the object centre, pointing down, held.
//! `grasp(pose, width)`: joint move to the pre-grasp 0.10 m back along the approach axis (the
//! TCP z axis), straight-line approach, close the gripper, straight-line lift 0.15 m, joint move
//! to the drop (home) pose.

use super::cartesian_path::{CartesianLimits, CartesianPath};
use super::joint_trajectory::{JointLimits, JointSample, JointTrajectory, PlanError};
use crate::model::{ArmChain, DOF, IkConfig};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// Height of the TCP above a pointed-at object, m.
pub const POINT_HEIGHT_M: f64 = 0.15;
/// Pre-grasp distance back along the approach axis, m.
pub const PRE_GRASP_M: f64 = 0.10;
/// Lift after the grasp, m.
pub const LIFT_M: f64 = 0.15;
/// Time given to the gripper to close, s.
pub const GRIPPER_TIME_S: f64 = 0.5;

/// One part of a task.
#[derive(Debug, Clone, PartialEq)]
pub enum Segment {
    /// A joint-space move.
    Joint(JointTrajectory),
    /// A straight TCP line.
    Line(CartesianPath),
    /// Hold still while the gripper closes to `width_m` with `force_n`.
    Gripper {
        /// Hold configuration, rad.
        q: [f64; DOF],
        /// Target finger distance, m.
        width_m: f64,
        /// Grasp force, N.
        force_n: f64,
    },
}

impl Segment {
    fn duration_s(&self) -> f64 {
        match self {
            Segment::Joint(j) => j.duration_s(),
            Segment::Line(l) => l.duration_s(),
            Segment::Gripper { .. } => GRIPPER_TIME_S,
        }
    }

    fn sample(&self, t: f64) -> JointSample {
        match self {
            Segment::Joint(j) => j.sample(t),
            Segment::Line(l) => l.sample(t),
            Segment::Gripper { q, .. } => JointSample {
                q: *q,
                dq: [0.0; DOF],
                ddq: [0.0; DOF],
            },
        }
    }

    fn goal(&self) -> [f64; DOF] {
        match self {
            Segment::Joint(j) => j.goal(),
            Segment::Line(l) => l.goal(),
            Segment::Gripper { q, .. } => *q,
        }
    }
}

/// What the task wants at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskSample {
    /// Desired joint state.
    pub joints: JointSample,
    /// The gripper segment running now: (width m, force N).
    pub gripper: Option<(f64, f64)>,
    /// Whether the task has finished.
    pub done: bool,
    /// Fraction of the task's duration elapsed, in [0, 1].
    pub progress: f64,
}

/// A sequence of segments.
#[derive(Debug, Clone, PartialEq)]
pub struct Task {
    segments: Vec<Segment>,
    duration_s: f64,
}

/// Everything a task is planned with.
#[derive(Debug, Clone, Copy)]
pub struct TaskPlanner<'a> {
    /// The arm.
    pub chain: &'a ArmChain,
    /// Joint limits (already scaled by the speed fraction).
    pub joints: JointLimits,
    /// Cartesian limits (already scaled).
    pub cartesian: CartesianLimits,
    /// Posture for IK and the drop pose, rad.
    pub home: [f64; DOF],
    /// Control period, s.
    pub dt_s: f64,
    /// IK settings.
    pub ik: IkConfig,
}

/// TCP pointing straight down (rotation diag(1, -1, -1)) at `position`.
pub fn pointing_down(position: Vector3<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(position),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
    )
}

impl TaskPlanner<'_> {
    fn solve(&self, pose: &Isometry3<f64>, seed: &[f64; DOF]) -> Result<[f64; DOF], PlanError> {
        self.chain
            .inverse(pose, seed, &self.home, &self.ik)
            .map(|s| s.q)
            .map_err(|e| PlanError::Unreachable(e.to_string()))
    }

    /// A joint move to `goal`.
    pub fn move_to(&self, q: &[f64; DOF], goal: &[f64; DOF]) -> Result<Task, PlanError> {
        Ok(Task::new(vec![Segment::Joint(JointTrajectory::plan(
            q,
            goal,
            &self.joints,
        )?)]))
    }

    /// Point at the object centred at `centre_in_base` (m).
    pub fn point_at(
        &self,
        q: &[f64; DOF],
        centre_in_base: Vector3<f64>,
    ) -> Result<Task, PlanError> {
        let pose = pointing_down(centre_in_base + Vector3::z() * POINT_HEIGHT_M);
        let goal = self.solve(&pose, q)?;
        self.move_to(q, &goal)
    }

    /// Grasp at TCP pose `grasp` with finger distance `width_m` and `force_n`.
    pub fn grasp(
        &self,
        q: &[f64; DOF],
        grasp: &Isometry3<f64>,
        width_m: f64,
        force_n: f64,
    ) -> Result<Task, PlanError> {
        let approach_axis = grasp.rotation * Vector3::z();
        let pre = Isometry3::from_parts(
            Translation3::from(grasp.translation.vector - approach_axis * PRE_GRASP_M),
            grasp.rotation,
        );
        let q_pre = self.solve(&pre, q)?;
        let to_pre = JointTrajectory::plan(q, &q_pre, &self.joints)?;
        let approach = CartesianPath::plan(
            self.chain,
            &q_pre,
            grasp,
            &self.cartesian,
            &self.joints,
            self.dt_s,
            &self.ik,
        )?;
        let q_grasp = approach.goal();
        let lifted = Isometry3::from_parts(
            Translation3::from(grasp.translation.vector + Vector3::z() * LIFT_M),
            grasp.rotation,
        );
        let lift = CartesianPath::plan(
            self.chain,
            &q_grasp,
            &lifted,
            &self.cartesian,
            &self.joints,
            self.dt_s,
            &self.ik,
        )?;
        let drop = JointTrajectory::plan(&lift.goal(), &self.home, &self.joints)?;
        Ok(Task::new(vec![
            Segment::Joint(to_pre),
            Segment::Line(approach),
            Segment::Gripper {
                q: q_grasp,
                width_m,
                force_n,
            },
            Segment::Line(lift),
            Segment::Joint(drop),
        ]))
    }
}

impl Task {
    fn new(segments: Vec<Segment>) -> Task {
        let duration_s = segments.iter().map(Segment::duration_s).sum();
        Task {
            segments,
            duration_s,
        }
    }

    /// Total duration, s.
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    /// The segments.
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// The desired state `t` s after the start. Allocation-free.
    pub fn sample(&self, t: f64) -> TaskSample {
        let mut start = 0.0;
        for segment in &self.segments {
            let d = segment.duration_s();
            if t < start + d {
                let gripper = match segment {
                    Segment::Gripper {
                        width_m, force_n, ..
                    } => Some((*width_m, *force_n)),
                    _ => None,
                };
                return TaskSample {
                    joints: segment.sample(t - start),
                    gripper,
                    done: false,
                    progress: (t / self.duration_s).clamp(0.0, 1.0),
                };
            }
            start += d;
        }
        let q = self.segments.last().map_or([0.0; DOF], Segment::goal);
        TaskSample {
            joints: JointSample {
                q,
                dq: [0.0; DOF],
                ddq: [0.0; DOF],
            },
            gripper: None,
            done: true,
            progress: 1.0,
        }
    }
}
