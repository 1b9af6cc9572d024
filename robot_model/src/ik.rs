//! Inverse kinematics: damped least squares on the geometric Jacobian, joint limits enforced by
//! clamping every step, and a null-space term that pulls towards a posture (the ready pose) so
//! the redundant seventh degree of freedom stays well-conditioned. Allocation-free.

use crate::chain::{ArmChain, DOF};
use nalgebra::{Isometry3, SMatrix, SVector, Vector3};

/// Solver settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkConfig {
    /// Position tolerance, m.
    pub position_tolerance_m: f64,
    /// Orientation tolerance, rad.
    pub rotation_tolerance_rad: f64,
    /// Iterations per attempt.
    pub max_iterations: u32,
    /// Damping lambda of the least squares, (m or rad).
    pub damping: f64,
    /// Gain of the null-space pull towards the posture, 1/iteration.
    pub posture_gain: f64,
    /// Largest joint step per iteration, rad.
    pub max_step_rad: f64,
    /// Extra starting configurations tried when the seed and the posture fail.
    pub restarts: u32,
    /// When no attempt meets the tolerances, the best one is still returned if its errors are
    /// within this many times them: a joint at its limit can stall the last digits of the
    /// descent.
    pub accept_factor: f64,
}

impl Default for IkConfig {
    fn default() -> Self {
        Self {
            position_tolerance_m: 1e-5,
            rotation_tolerance_rad: 1e-5,
            max_iterations: 150,
            damping: 1e-3,
            posture_gain: 0.05,
            max_step_rad: 0.25,
            restarts: 64,
            accept_factor: 10.0,
        }
    }
}

/// Why no configuration was returned.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error(
    "pose unreachable within the joint limits: best position error {position_error_m:.6} m, rotation error {rotation_error_rad:.6} rad"
)]
pub struct Unreachable {
    /// Position error of the best configuration found, m.
    pub position_error_m: f64,
    /// Rotation error of the best configuration found, rad.
    pub rotation_error_rad: f64,
}

/// A solution and its cost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkSolution {
    /// Joint angles, rad, inside the limits.
    pub q: [f64; DOF],
    /// Iterations used (over all attempts).
    pub iterations: u32,
}

/// 6D error (position; orientation as a rotation vector), base frame.
fn pose_error(target: &Isometry3<f64>, current: &Isometry3<f64>) -> SVector<f64, 6> {
    let dp: Vector3<f64> = target.translation.vector - current.translation.vector;
    let dr = (target.rotation * current.rotation.inverse()).scaled_axis();
    SVector::<f64, 6>::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}

impl ArmChain {
    /// Solves for a configuration whose TCP is at `target` (base frame), starting from `seed`,
    /// then from `posture`, then from up to `restarts` fixed quasi-random configurations spread
    /// over the joint ranges (the same ones on every call: the solver is deterministic). The
    /// null-space term pulls towards `posture`.
    pub fn inverse(
        &self,
        target: &Isometry3<f64>,
        seed: &[f64; DOF],
        posture: &[f64; DOF],
        config: &IkConfig,
    ) -> Result<IkSolution, Unreachable> {
        let mut best = Unreachable {
            position_error_m: f64::INFINITY,
            rotation_error_rad: f64::INFINITY,
        };
        let mut best_q = *seed;
        let mut iterations = 0;
        for attempt in 0..2 + config.restarts {
            let mut q = match attempt {
                0 => *seed,
                1 => *posture,
                k => self.spread(k - 2),
            };
            self.clamp(&mut q);
            match self.descend(target, &mut q, posture, config, &mut iterations) {
                Ok(()) => return Ok(IkSolution { q, iterations }),
                Err(e)
                    if e.position_error_m + e.rotation_error_rad
                        < best.position_error_m + best.rotation_error_rad =>
                {
                    best = e;
                    best_q = q;
                }
                Err(_) => {}
            }
        }
        // `best` was measured before the last step of its descent: measure `best_q` itself.
        let e = pose_error(target, &self.forward(&best_q).tcp);
        let (p, r) = (e.fixed_rows::<3>(0).norm(), e.fixed_rows::<3>(3).norm());
        if p < config.accept_factor * config.position_tolerance_m
            && r < config.accept_factor * config.rotation_tolerance_rad
        {
            return Ok(IkSolution {
                q: best_q,
                iterations,
            });
        }
        Err(best)
    }

    /// The k-th point of a Kronecker (golden-ratio) sequence over the joint ranges.
    fn spread(&self, k: u32) -> [f64; DOF] {
        // Fractional parts of multiples of the square roots of the first primes: a low-discrepancy
        // sequence, well spread and deterministic.
        const ALPHA: [f64; DOF] = [
            0.414_213_562,
            0.732_050_808,
            0.236_067_977,
            0.645_751_311,
            0.316_624_790,
            0.605_551_275,
            0.123_105_626,
        ];
        core::array::from_fn(|i| {
            let u = (0.5 + ALPHA[i] * f64::from(k + 1)).fract();
            let j = &self.joints[i];
            j.lower + (j.upper - j.lower) * (0.05 + 0.9 * u)
        })
    }

    fn clamp(&self, q: &mut [f64; DOF]) {
        for i in 0..DOF {
            q[i] = q[i].clamp(self.joints[i].lower, self.joints[i].upper);
        }
    }

    fn descend(
        &self,
        target: &Isometry3<f64>,
        q: &mut [f64; DOF],
        posture: &[f64; DOF],
        c: &IkConfig,
        iterations: &mut u32,
    ) -> Result<(), Unreachable> {
        let mut error = Unreachable {
            position_error_m: f64::INFINITY,
            rotation_error_rad: f64::INFINITY,
        };
        for _ in 0..c.max_iterations {
            *iterations += 1;
            let frames = self.forward(q);
            let e = pose_error(target, &frames.tcp);
            error = Unreachable {
                position_error_m: e.fixed_rows::<3>(0).norm(),
                rotation_error_rad: e.fixed_rows::<3>(3).norm(),
            };
            if error.position_error_m < c.position_tolerance_m
                && error.rotation_error_rad < c.rotation_tolerance_rad
            {
                return Ok(());
            }
            // Close to the target, damping and the posture pull only slow the last digits down:
            // finish with (almost) undamped Gauss-Newton steps.
            let near = error.position_error_m + error.rotation_error_rad < 1e-3;
            let (damping, gain) = if near {
                (c.damping * 1e-2, 0.0)
            } else {
                (c.damping, c.posture_gain)
            };
            let j = self.jacobian(&frames);
            let jjt = j * j.transpose() + SMatrix::<f64, 6, 6>::identity() * (damping * damping);
            let Some(chol) = jjt.cholesky() else {
                return Err(error);
            };
            let pinv = j.transpose() * chol.inverse();
            let null = SMatrix::<f64, DOF, DOF>::identity() - pinv * j;
            let pull = SVector::<f64, DOF>::from_fn(|i, _| gain * (posture[i] - q[i]));
            let dq = pinv * e + null * pull;
            let scale = (c.max_step_rad / dq.amax()).min(1.0);
            for i in 0..DOF {
                q[i] += dq[i] * scale;
            }
            self.clamp(q);
        }
        Err(error)
    }
}
