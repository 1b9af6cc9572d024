//! External torque on the joints: what the arm measures minus what the model says the measured
//! motion needs, low-passed. A collision shows up here before it shows up as a following error.
//!
//! Convention (documented on [`shm_types::ArmState::tau_measured`]): the torque a state reports
//! is the link-side joint torque, gravity excluded, over the cycle that ended at that state. So
//! the motion of the step from the previous state `k` to this one needs
//! `M(q_k) (dq_{k+1} - dq_k) / dt + c(q_k, dq_k)`, plus the torques that hold the load in the
//! hand (once identified, see [`super::HeldLoad`]), and anything beyond that came from outside.

use super::HeldLoad;
use robot_model::{ArmDynamics, DOF};
use shm_types::ArmState;

/// Cut-off of the estimate's low-pass, Hz: fast enough for a collision, slower than the noise of
/// a differenced velocity.
pub const CUTOFF_HZ: f64 = 50.0;

/// The estimator's memory: the previous state and the filtered estimate.
#[derive(Debug, Clone, Default)]
pub struct ExternalTorque {
    previous: Option<([f64; DOF], [f64; DOF])>,
    filtered: [f64; DOF],
}

impl ExternalTorque {
    /// An estimator without history.
    pub fn new() -> Self {
        Self::default()
    }

    /// Updates with `state`, `dt_ns` of robot time after the previous one, the hand holding
    /// `load`. Returns the filtered estimate (Nm), or `None` when there is no one-cycle step to
    /// difference (first state, or a gap). Allocation-free.
    pub fn update(
        &mut self,
        model: &ArmDynamics,
        load: &HeldLoad,
        state: &ArmState,
        dt_ns: u64,
        period_ns: u64,
    ) -> Option<[f64; DOF]> {
        let previous = self.previous.replace((state.q, state.dq));
        let (q, dq) = previous?;
        if dt_ns != period_ns {
            return None;
        }
        let dt = dt_ns as f64 * 1e-9;
        let ddq: [f64; DOF] = core::array::from_fn(|i| (state.dq[i] - dq[i]) / dt);
        let motion = model.rnea(&q, &dq, &ddq, false);
        let holding = load.gravity(model, &q);
        let expected: [f64; DOF] = core::array::from_fn(|i| motion[i] + holding[i]);
        let wc_dt = std::f64::consts::TAU * CUTOFF_HZ * dt;
        let alpha = wc_dt / (1.0 + wc_dt);
        for i in 0..DOF {
            let raw = state.tau_measured[i] - expected[i];
            self.filtered[i] += alpha * (raw - self.filtered[i]);
        }
        Some(self.filtered)
    }

    /// The last filtered estimate, Nm (zero before the first).
    pub fn latest(&self) -> [f64; DOF] {
        self.filtered
    }

    /// Forgets the history (the arm was not controlled, or the stream restarted).
    pub fn reset(&mut self) {
        *self = Self::default();
    }
}
