//! Synchronised point-to-point joint motion with bounded velocity, acceleration and jerk.
//!
//! All joints share one time scaling `s(tau)`, the quintic 10 tau^3 - 15 tau^4 + 6 tau^5, so
//! they start and stop together (libfranka's MotionGenerator synchronises to the slowest joint
//! the same way) and end at rest with zero acceleration. Its derivative bounds are exact:
//! max s' = 15/8, max |s''| = 10 / sqrt(3), max |s'''| = 60, so the duration
//! `T = max_i max(15/8 |d_i| / dq_i, sqrt(10/sqrt(3) |d_i| / ddq_i), cbrt(60 |d_i| / jerk_i))`
//! keeps every joint within its limits by construction.

use igrasp_config::RobotConfig;
use robot_model::DOF;

const S1_MAX: f64 = 15.0 / 8.0;
const S2_MAX: f64 = 5.773_502_691_896_258; // 10 / sqrt(3)
const S3_MAX: f64 = 60.0;

/// Velocity, acceleration and jerk limits per joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Position limits (lower, upper), rad.
    pub q: [(f64, f64); DOF],
    /// Velocity limits, rad/s.
    pub dq: [f64; DOF],
    /// Acceleration limits, rad/s^2.
    pub ddq: [f64; DOF],
    /// Jerk limits, rad/s^3.
    pub jerk: [f64; DOF],
}

impl JointLimits {
    /// The robot's limits scaled by `fraction` (in (0, 1]) for dq, ddq and jerk.
    pub fn from_config(robot: &RobotConfig, fraction: f64) -> Self {
        let f = fraction.clamp(1e-3, 1.0);
        Self {
            q: core::array::from_fn(|i| (robot.q_min_rad[i], robot.q_max_rad[i])),
            dq: robot.dq_max_rad_per_s.map(|v| v * f),
            ddq: robot.ddq_max_rad_per_s2.map(|v| v * f),
            jerk: robot.jerk_max_rad_per_s3.map(|v| v * f),
        }
    }
}

/// Why a motion was not planned.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// A goal joint angle lies outside the position limits.
    #[error("joint {joint}: goal {value} rad is outside [{lower}, {upper}]")]
    OutsideLimits {
        /// Joint index, 1-based.
        joint: usize,
        /// The goal angle.
        value: f64,
        /// Lower limit.
        lower: f64,
        /// Upper limit.
        upper: f64,
    },
    /// No joint configuration reaches a pose of the path.
    #[error("unreachable: {0}")]
    Unreachable(String),
    /// The path needs joint speeds beyond the limits even when slowed down.
    #[error("the Cartesian path needs joint {joint} faster than its limits allow")]
    TooFast {
        /// Joint index, 1-based.
        joint: usize,
    },
}

/// Desired joint state at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointSample {
    /// Positions, rad.
    pub q: [f64; DOF],
    /// Velocities, rad/s.
    pub dq: [f64; DOF],
    /// Accelerations, rad/s^2.
    pub ddq: [f64; DOF],
}

/// A planned joint move.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointTrajectory {
    start: [f64; DOF],
    delta: [f64; DOF],
    duration_s: f64,
}

impl JointTrajectory {
    /// Plans from `start` to `goal` (rad) within `limits`.
    pub fn plan(
        start: &[f64; DOF],
        goal: &[f64; DOF],
        limits: &JointLimits,
    ) -> Result<Self, PlanError> {
        let mut duration_s: f64 = 0.0;
        let mut delta = [0.0; DOF];
        for i in 0..DOF {
            let (lower, upper) = limits.q[i];
            if !(goal[i] >= lower && goal[i] <= upper) {
                return Err(PlanError::OutsideLimits {
                    joint: i + 1,
                    value: goal[i],
                    lower,
                    upper,
                });
            }
            delta[i] = goal[i] - start[i];
            let d = delta[i].abs();
            let t = (S1_MAX * d / limits.dq[i])
                .max((S2_MAX * d / limits.ddq[i]).sqrt())
                .max((S3_MAX * d / limits.jerk[i]).cbrt());
            duration_s = duration_s.max(t);
        }
        Ok(Self {
            start: *start,
            delta,
            duration_s,
        })
    }

    /// Duration, s.
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    /// The same path taking `duration_s` (never shorter than planned, so it stays within the
    /// limits: velocity scales with 1/T, acceleration 1/T^2, jerk 1/T^3).
    pub fn slowed_to(&self, duration_s: f64) -> Self {
        Self {
            duration_s: self.duration_s.max(duration_s),
            ..*self
        }
    }

    /// The goal, rad.
    pub fn goal(&self) -> [f64; DOF] {
        core::array::from_fn(|i| self.start[i] + self.delta[i])
    }

    /// The desired state `t` s after the start (held at the ends). Allocation-free.
    pub fn sample(&self, t: f64) -> JointSample {
        if self.duration_s <= 0.0 {
            return JointSample {
                q: self.goal(),
                dq: [0.0; DOF],
                ddq: [0.0; DOF],
            };
        }
        let tau = (t / self.duration_s).clamp(0.0, 1.0);
        let (t2, t3) = (tau * tau, tau * tau * tau);
        let s = t3 * (10.0 - 15.0 * tau + 6.0 * t2);
        let ds = 30.0 * t2 * (1.0 - tau) * (1.0 - tau) / self.duration_s;
        let dds =
            60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / (self.duration_s * self.duration_s);
        JointSample {
            q: core::array::from_fn(|i| self.start[i] + self.delta[i] * s),
            dq: core::array::from_fn(|i| self.delta[i] * ds),
            ddq: core::array::from_fn(|i| self.delta[i] * dds),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use igrasp_config::Config;
    use proptest::prelude::*;

    fn limits() -> JointLimits {
        JointLimits::from_config(&Config::defaults().unwrap().robot, 1.0)
    }

    #[test]
    fn starts_and_ends_at_rest_on_the_goal() {
        let l = limits();
        let (a, b) = (
            [0.0, -0.5, 0.0, -2.0, 0.0, 1.5, 0.5],
            [0.5, 0.2, -0.3, -1.0, 0.4, 2.0, -0.5],
        );
        let traj = JointTrajectory::plan(&a, &b, &l).unwrap();
        assert_eq!(traj.sample(0.0).q, a);
        let end = traj.sample(traj.duration_s());
        assert!(end.q.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12));
        assert!(end.dq.iter().chain(&end.ddq).all(|v| v.abs() < 1e-12));
        assert_eq!(traj.sample(traj.duration_s() + 5.0).q, end.q);
    }

    #[test]
    fn a_goal_outside_the_limits_is_refused() {
        let e = JointTrajectory::plan(&[0.0; DOF], &[0.0, 0.0, 0.0, 0.5, 0.0, 1.0, 0.0], &limits())
            .unwrap_err();
        assert!(
            matches!(e, PlanError::OutsideLimits { joint: 4, .. }),
            "{e}"
        );
    }

    proptest! {
        #[test]
        fn never_exceeds_dq_ddq_jerk_and_ends_at_rest(
            a in prop::array::uniform7(0.0f64..1.0),
            b in prop::array::uniform7(0.0f64..1.0),
            fraction in 0.05f64..1.0,
        ) {
            let l = JointLimits::from_config(&Config::defaults().unwrap().robot, fraction);
            let at = |u: &[f64; DOF]| -> [f64; DOF] { core::array::from_fn(|i| l.q[i].0 + u[i] * (l.q[i].1 - l.q[i].0)) };
            let (start, goal) = (at(&a), at(&b));
            let traj = JointTrajectory::plan(&start, &goal, &l).unwrap();
            let dt = 1e-3;
            let steps = (traj.duration_s() / dt).ceil() as usize + 1;
            let mut previous = traj.sample(0.0);
            for k in 1..=steps {
                let s = traj.sample(k as f64 * dt);
                for i in 0..DOF {
                    prop_assert!(s.q[i] >= l.q[i].0 - 1e-12 && s.q[i] <= l.q[i].1 + 1e-12);
                    prop_assert!(s.dq[i].abs() <= l.dq[i] * (1.0 + 1e-9));
                    prop_assert!(s.ddq[i].abs() <= l.ddq[i] * (1.0 + 1e-9));
                    // Jerk from the analytic acceleration, differenced over one cycle.
                    let jerk = (s.ddq[i] - previous.ddq[i]) / dt;
                    prop_assert!(jerk.abs() <= l.jerk[i] * (1.0 + 1e-6), "joint {} jerk {} > {}", i, jerk, l.jerk[i]);
                }
                previous = s;
            }
            let end = traj.sample(traj.duration_s());
            prop_assert!(end.dq.iter().chain(&end.ddq).all(|v| v.abs() < 1e-9));
        }
    }
}
