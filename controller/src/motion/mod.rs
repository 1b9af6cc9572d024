//! Motion generation: synchronised joint moves ([`JointTrajectory`]), straight TCP lines
//! ([`CartesianPath`]) and the tasks built from them ([`TaskPlanner::point_at`],
//! [`TaskPlanner::grasp`]). Planning allocates; sampling at 1 kHz does not.

mod cartesian_path;
mod joint_trajectory;
mod task;

pub use cartesian_path::{CartesianLimits, CartesianPath};
pub use joint_trajectory::{JointLimits, JointSample, JointTrajectory, PlanError};
pub use task::{
    GRIPPER_TIME_S, LIFT_M, POINT_HEIGHT_M, PRE_GRASP_M, Segment, Task, TaskPlanner, TaskSample,
    pointing_down,
};
