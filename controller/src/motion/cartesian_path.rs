//! Straight-line TCP motion: position along a line and orientation along the shortest rotation
//! (slerp), on the same quintic time scaling as joint moves, converted to joints by IK at every
//! control period when planned. Sampling interpolates the stored joint samples: no IK and no
//! allocation on the control path, and the joint velocity and acceleration limits are checked
//! before the motion starts (the path is slowed down until they hold, or refused).

use super::joint_trajectory::{JointLimits, JointSample, PlanError};
use nalgebra::Isometry3;
use robot_model::{ArmChain, DOF, IkConfig};

/// Cartesian speed limits (REFERENCE.md section 3), scaled by the request's speed fraction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartesianLimits {
    /// Linear velocity, m/s.
    pub velocity_m_per_s: f64,
    /// Linear acceleration, m/s^2.
    pub acceleration_m_per_s2: f64,
    /// Angular velocity, rad/s.
    pub angular_velocity_rad_per_s: f64,
    /// Angular acceleration, rad/s^2.
    pub angular_acceleration_rad_per_s2: f64,
}

impl CartesianLimits {
    /// The Panda's limits times `fraction`.
    pub fn panda(fraction: f64) -> Self {
        let f = fraction.clamp(1e-3, 1.0);
        Self {
            velocity_m_per_s: 1.7 * f,
            acceleration_m_per_s2: 13.0 * f,
            angular_velocity_rad_per_s: 2.5 * f,
            angular_acceleration_rad_per_s2: 25.0 * f,
        }
    }
}

/// A planned straight-line TCP motion.
#[derive(Debug, Clone, PartialEq)]
pub struct CartesianPath {
    /// Joint samples every `dt_s`, the first at the start.
    samples: Vec<[f64; DOF]>,
    dt_s: f64,
}

impl CartesianPath {
    /// Plans from joint configuration `start_q` to TCP pose `goal` (base frame).
    pub fn plan(
        chain: &ArmChain,
        start_q: &[f64; DOF],
        goal: &Isometry3<f64>,
        cartesian: &CartesianLimits,
        joints: &JointLimits,
        dt_s: f64,
        ik: &IkConfig,
    ) -> Result<Self, PlanError> {
        let start = chain.forward(start_q).tcp;
        let distance = (goal.translation.vector - start.translation.vector).norm();
        let angle = start.rotation.angle_to(&goal.rotation);
        let mut duration = (1.875 * distance / cartesian.velocity_m_per_s)
            .max((5.774 * distance / cartesian.acceleration_m_per_s2).sqrt())
            .max(1.875 * angle / cartesian.angular_velocity_rad_per_s)
            .max((5.774 * angle / cartesian.angular_acceleration_rad_per_s2).sqrt())
            .max(dt_s);
        let mut last_error = PlanError::TooFast { joint: 1 };
        for _ in 0..6 {
            match Self::sample_path(chain, start_q, &start, goal, duration, joints, dt_s, ik) {
                Ok(samples) => return Ok(Self { samples, dt_s }),
                Err(e @ PlanError::TooFast { .. }) => {
                    last_error = e;
                    duration *= 1.5;
                }
                Err(e) => return Err(e),
            }
        }
        Err(last_error)
    }

    #[allow(clippy::too_many_arguments)]
    fn sample_path(
        chain: &ArmChain,
        start_q: &[f64; DOF],
        start: &Isometry3<f64>,
        goal: &Isometry3<f64>,
        duration: f64,
        joints: &JointLimits,
        dt_s: f64,
        ik: &IkConfig,
    ) -> Result<Vec<[f64; DOF]>, PlanError> {
        let steps = (duration / dt_s).ceil() as usize;
        let mut samples = Vec::with_capacity(steps + 1);
        samples.push(*start_q);
        // Track from the previous sample without restarts, to a tolerance far below the motion per
        // period, so that differencing the samples measures the motion and not solver noise.
        let tracking = IkConfig {
            restarts: 0,
            position_tolerance_m: 1e-10,
            rotation_tolerance_rad: 1e-10,
            ..*ik
        };
        for k in 1..=steps {
            let tau = (k as f64 / steps as f64).min(1.0);
            let s = tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau);
            let translation = start.translation.vector.lerp(&goal.translation.vector, s);
            let rotation = start.rotation.slerp(&goal.rotation, s);
            let pose = Isometry3::from_parts(translation.into(), rotation);
            let previous = samples[k - 1];
            let q = chain
                .inverse(&pose, &previous, &previous, &tracking)
                .map_err(|e| PlanError::Unreachable(e.to_string()))?;
            samples.push(q.q);
        }
        // Joint velocity, acceleration and jerk by differences over one period (the path starts
        // and ends at rest, so the samples before the first one repeat it).
        let at = |k: isize, i: usize| samples[k.max(0) as usize][i];
        for k in 1..samples.len() as isize {
            for i in 0..DOF {
                let v = (at(k, i) - at(k - 1, i)) / dt_s;
                let a = (at(k, i) - 2.0 * at(k - 1, i) + at(k - 2, i)) / (dt_s * dt_s);
                let j = (at(k, i) - 3.0 * at(k - 1, i) + 3.0 * at(k - 2, i) - at(k - 3, i))
                    / (dt_s * dt_s * dt_s);
                if v.abs() > joints.dq[i] || a.abs() > joints.ddq[i] || j.abs() > joints.jerk[i] {
                    return Err(PlanError::TooFast { joint: i + 1 });
                }
            }
        }
        Ok(samples)
    }

    /// Duration, s.
    pub fn duration_s(&self) -> f64 {
        (self.samples.len() - 1) as f64 * self.dt_s
    }

    /// The last joint configuration, rad.
    pub fn goal(&self) -> [f64; DOF] {
        self.samples[self.samples.len() - 1]
    }

    /// The desired state `t` s after the start. Allocation-free.
    ///
    /// Between the stored samples, position, velocity (central difference) and acceleration
    /// (second difference) are interpolated linearly, so a stop or a preemption starts from the
    /// path's real acceleration; from the end on, the goal at rest.
    pub fn sample(&self, t: f64) -> JointSample {
        let last = self.samples.len() - 1;
        if t >= self.duration_s() || last == 0 {
            return JointSample {
                q: self.goal(),
                dq: [0.0; DOF],
                ddq: [0.0; DOF],
            };
        }
        let x = (t / self.dt_s).max(0.0);
        let k = (x.floor() as usize).min(last - 1);
        let frac = x - k as f64;
        // Before the first sample and after the last the path is at rest.
        let at = |k: isize| self.samples[k.clamp(0, last as isize) as usize];
        let knot = |k: usize| -> JointSample {
            let (prev, here, next) = (at(k as isize - 1), at(k as isize), at(k as isize + 1));
            JointSample {
                q: here,
                dq: core::array::from_fn(|i| (next[i] - prev[i]) / (2.0 * self.dt_s)),
                ddq: core::array::from_fn(|i| {
                    (next[i] - 2.0 * here[i] + prev[i]) / (self.dt_s * self.dt_s)
                }),
            }
        };
        let (a, b) = (knot(k), knot(k + 1));
        let lerp = |x: &[f64; DOF], y: &[f64; DOF]| -> [f64; DOF] {
            core::array::from_fn(|i| x[i] + (y[i] - x[i]) * frac)
        };
        JointSample {
            q: lerp(&a.q, &b.q),
            dq: lerp(&a.dq, &b.dq),
            ddq: lerp(&a.ddq, &b.ddq),
        }
    }

    /// The configurations the path was sampled at, one per control period, rad.
    pub fn samples(&self) -> &[[f64; DOF]] {
        &self.samples
    }
}
