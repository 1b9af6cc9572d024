//! Robot tasks built from motion segments: pointing at an object and grasping it.
//!
//! `point_at(centre)`: TCP 0.15 m above the object centre, pointing down, held.
//! `grasp(pose, width)`: open the gripper, joint move to the pre-grasp 0.10 m back along the
//! approach axis (the TCP z axis), wait there until the fingers are open, hold still while the
//! empty hand is weighed, straight-line approach, close the gripper, check the grasp,
//! straight-line lift 0.15 m, hold still while the object is weighed, joint move to the drop
//! (home) pose. The controller's state machine steps through the segments; only the timed ones move
//! the arm, and every boundary between segments is a rest point.

use super::cartesian_path::{CartesianLimits, CartesianPath};
use super::joint_trajectory::{JointLimits, JointSample, JointTrajectory, PlanError};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use robot_model::{ArmChain, DOF, IkConfig, PANDA};

/// Height of the TCP above a pointed-at object, m.
pub const POINT_HEIGHT_M: f64 = 0.15;
/// Pre-grasp distance back along the approach axis, m.
pub const PRE_GRASP_M: f64 = 0.10;
/// Lift after the grasp, m.
pub const LIFT_M: f64 = 0.15;
/// Time given to the gripper to close: a full stroke at the fingers' speed, plus margin, s.
pub const GRIPPER_TIME_S: f64 = PANDA.hand.max_width_m / PANDA.hand.finger_speed_m_per_s + 0.2;
/// Clearance the open fingers need beyond the object's width before the approach, m.
pub const OPEN_CLEARANCE_M: f64 = 0.01;
/// Largest TCP speed, m/s, and acceleration, m/s^2, of a grasp's approach and lift: near the
/// object slowly, so the arm tracks the line to a millimetre or two instead of overshooting
/// it onto the object's top (the hand's underside clears it by under a centimetre).
pub const APPROACH_SPEED_M_PER_S: f64 = 0.1;
/// See [`APPROACH_SPEED_M_PER_S`].
pub const APPROACH_ACCELERATION_M_PER_S2: f64 = 0.5;
/// Grasp tolerances below and above the commanded width, m. Wider than the Franka Hand's 5 mm
/// defaults: the width comes from perception, whose depth silhouettes measure a round object up
/// to a centimetre wide, and an empty grasp still closes far outside it.
pub const GRASP_EPSILON_M: f64 = 0.015;
/// How long the arm holds still after the lift before the torques count towards the object's
/// weight, s: the lift's deceleration and the object's swing die out.
pub const LOAD_SETTLE_S: f64 = 0.25;
/// How long the holding torques are averaged, s.
pub const LOAD_WINDOW_S: f64 = 0.25;

/// The tolerance below the commanded width: [`GRASP_EPSILON_M`], but at most half the width, so
/// fingers closed on nothing never pass for a grasp of a thin object.
pub fn grasp_epsilon_inner_m(width_m: f64) -> f64 {
    GRASP_EPSILON_M.min(0.5 * width_m)
}

/// What the gripper is told at the start of a [`Segment::Gripper`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GripperMove {
    /// Open fully.
    Open,
    /// Close on an object `width_m` wide (finger distance, m) with `force_n` (N).
    Grasp {
        /// Object width, m.
        width_m: f64,
        /// Force, N.
        force_n: f64,
    },
}

/// One part of a task.
#[derive(Debug, Clone, PartialEq)]
pub enum Segment {
    /// A joint-space move.
    Joint(JointTrajectory),
    /// A straight TCP line.
    Line(CartesianPath),
    /// Command the gripper and hold still for `duration_s` (0: do not wait for it).
    Gripper {
        /// Hold configuration, rad.
        q: [f64; DOF],
        /// The command.
        command: GripperMove,
        /// How long to hold, s.
        duration_s: f64,
    },
    /// Hold still until the fingers are at least `min_width_m` apart (time stands still here;
    /// the controller gives up after a time-out).
    AwaitOpen {
        /// Hold configuration, rad.
        q: [f64; DOF],
        /// Finger distance needed, m.
        min_width_m: f64,
    },
    /// Decide, once, whether the gripper holds the object: it does when `grasped` is reported
    /// and the fingers stopped within (width - eps_inner, width + eps_outer).
    CheckGrasp {
        /// Hold configuration, rad.
        q: [f64; DOF],
        /// Object width, m.
        width_m: f64,
        /// Tolerance below, m.
        epsilon_inner_m: f64,
        /// Tolerance above, m.
        epsilon_outer_m: f64,
    },
    /// Hold still for `settle_s`, then average the joint torques for `window_s`. With the hand
    /// empty they are the tare (what the arm's model of itself leaves over near where the
    /// object will be weighed); holding the object, the load is the point mass at the TCP that
    /// the torques beyond the tare hold (skipped after a missed grasp).
    Weigh {
        /// Hold configuration, rad.
        q: [f64; DOF],
        /// Time before the torques count, s.
        settle_s: f64,
        /// Time they are averaged over, s.
        window_s: f64,
        /// What the hand holds.
        hand: WeighedHand,
    },
}

/// What a [`Segment::Weigh`] weighs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WeighedHand {
    /// The empty hand: the tare.
    Empty,
    /// The hand with the object just grasped.
    Holding,
}

impl Segment {
    /// Duration, s (0 for the instantaneous and waiting segments).
    pub fn duration_s(&self) -> f64 {
        match self {
            Segment::Joint(j) => j.duration_s(),
            Segment::Line(l) => l.duration_s(),
            Segment::Gripper { duration_s, .. } => *duration_s,
            Segment::Weigh {
                settle_s, window_s, ..
            } => settle_s + window_s,
            Segment::AwaitOpen { .. } | Segment::CheckGrasp { .. } => 0.0,
        }
    }

    /// The desired state `t` s into the segment. Allocation-free.
    pub fn sample(&self, t: f64) -> JointSample {
        match self {
            Segment::Joint(j) => j.sample(t),
            Segment::Line(l) => l.sample(t),
            Segment::Gripper { q, .. }
            | Segment::AwaitOpen { q, .. }
            | Segment::CheckGrasp { q, .. }
            | Segment::Weigh { q, .. } => JointSample {
                q: *q,
                dq: [0.0; DOF],
                ddq: [0.0; DOF],
            },
        }
    }

    /// Where the segment starts, rad.
    pub fn start(&self) -> [f64; DOF] {
        self.sample(0.0).q
    }

    /// Where the segment ends, rad.
    pub fn goal(&self) -> [f64; DOF] {
        match self {
            Segment::Joint(j) => j.goal(),
            Segment::Line(l) => l.goal(),
            Segment::Gripper { q, .. }
            | Segment::AwaitOpen { q, .. }
            | Segment::CheckGrasp { q, .. }
            | Segment::Weigh { q, .. } => *q,
        }
    }
}

/// What the task wants at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskSample {
    /// Desired joint state.
    pub joints: JointSample,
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
        let slow = CartesianLimits {
            velocity_m_per_s: self.cartesian.velocity_m_per_s.min(APPROACH_SPEED_M_PER_S),
            acceleration_m_per_s2: self
                .cartesian
                .acceleration_m_per_s2
                .min(APPROACH_ACCELERATION_M_PER_S2),
            ..self.cartesian
        };
        let approach = CartesianPath::plan(
            self.chain,
            &q_pre,
            grasp,
            &slow,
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
            &slow,
            &self.joints,
            self.dt_s,
            &self.ik,
        )?;
        let q_lifted = lift.goal();
        let drop = JointTrajectory::plan(&q_lifted, &self.home, &self.joints)?;
        Ok(Task::new(vec![
            // Opens while the arm moves to the pre-grasp; the approach waits for it.
            Segment::Gripper {
                q: *q,
                command: GripperMove::Open,
                duration_s: 0.0,
            },
            Segment::Joint(to_pre),
            Segment::AwaitOpen {
                q: q_pre,
                min_width_m: (width_m + OPEN_CLEARANCE_M).min(PANDA.hand.max_width_m),
            },
            Segment::Weigh {
                q: q_pre,
                settle_s: LOAD_SETTLE_S,
                window_s: LOAD_WINDOW_S,
                hand: WeighedHand::Empty,
            },
            Segment::Line(approach),
            Segment::Gripper {
                q: q_grasp,
                command: GripperMove::Grasp { width_m, force_n },
                duration_s: GRIPPER_TIME_S,
            },
            Segment::CheckGrasp {
                q: q_grasp,
                width_m,
                epsilon_inner_m: grasp_epsilon_inner_m(width_m),
                epsilon_outer_m: GRASP_EPSILON_M,
            },
            Segment::Line(lift),
            Segment::Weigh {
                q: q_lifted,
                settle_s: LOAD_SETTLE_S,
                window_s: LOAD_WINDOW_S,
                hand: WeighedHand::Holding,
            },
            Segment::Joint(drop),
        ]))
    }
}

impl Task {
    /// A task of `segments` (not empty).
    pub fn new(segments: Vec<Segment>) -> Task {
        let duration_s = segments.iter().map(Segment::duration_s).sum();
        Task {
            segments,
            duration_s,
        }
    }

    /// Total duration of the timed segments, s (waiting segments add their wait).
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    /// The segments.
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// Where the task starts, rad.
    pub fn start(&self) -> [f64; DOF] {
        self.segments.first().map_or([0.0; DOF], Segment::start)
    }

    /// Where the task ends, rad.
    pub fn goal(&self) -> [f64; DOF] {
        self.segments.last().map_or([0.0; DOF], Segment::goal)
    }

    /// The desired state `t` s after the start, as if no segment waited. Allocation-free.
    pub fn sample(&self, t: f64) -> TaskSample {
        let mut start = 0.0;
        for segment in &self.segments {
            let d = segment.duration_s();
            if t < start + d {
                return TaskSample {
                    joints: segment.sample(t - start),
                    done: false,
                    progress: (t / self.duration_s).clamp(0.0, 1.0),
                };
            }
            start += d;
        }
        TaskSample {
            joints: JointSample {
                q: self.goal(),
                dq: [0.0; DOF],
                ddq: [0.0; DOF],
            },
            done: true,
            progress: 1.0,
        }
    }
}
