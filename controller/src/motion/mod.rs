//! Motion generation: synchronised joint moves ([`JointTrajectory`]), straight TCP lines
//! ([`CartesianPath`]) and the tasks built from them ([`TaskPlanner::point_at`],
//! [`TaskPlanner::grasp`]), and the jerk-bounded [`StopProfile`]. Planning allocates; sampling
//! at 1 kHz does not.

mod braking_curve;
mod cartesian_path;
mod joint_trajectory;
mod stop_profile;
mod task;

pub use braking_curve::BrakingCurve;
pub use cartesian_path::{CartesianLimits, CartesianPath};
pub use joint_trajectory::{JointLimits, JointSample, JointTrajectory, PlanError};
pub use stop_profile::StopProfile;
pub use task::{
    GRASP_EPSILON_M, GRIPPER_TIME_S, GripperMove, LIFT_M, LOAD_SETTLE_S, LOAD_WINDOW_S,
    OPEN_CLEARANCE_M, POINT_HEIGHT_M, PRE_GRASP_M, Segment, Task, TaskPlanner, TaskSample,
    WeighedHand, grasp_epsilon_inner_m, pointing_down,
};
