//! Joint-space impedance: `tau = K (q_d - q) - D dq + c(q, dq)`, low-passed, rate-limited and
//! saturated, the law of libfranka's joint-impedance example (REFERENCE.md section 5).

use igrasp_config::Config;
use shm_types::N_JOINTS;

/// The joint-impedance law with its filter state.
#[derive(Debug, Clone)]
pub struct JointImpedance {
    /// Stiffness K, Nm/rad.
    stiffness: [f64; N_JOINTS],
    /// Damping D, Nm s/rad.
    damping: [f64; N_JOINTS],
    /// Torque limits, Nm.
    tau_max: [f64; N_JOINTS],
    /// Largest torque change per cycle, Nm.
    max_step_nm: f64,
    /// First-order low-pass weight of the new value, in (0, 1].
    lowpass_alpha: f64,
    /// Last commanded torque, Nm (None before the first command).
    last_tau: Option<[f64; N_JOINTS]>,
}

impl JointImpedance {
    /// Gains and limits from the configuration.
    pub fn new(config: &Config) -> Self {
        let rate = f64::from(config.controller.rate_hz);
        let wc_dt = std::f64::consts::TAU * config.controller.lowpass_cutoff_hz / rate;
        Self {
            stiffness: config.controller.stiffness_nm_per_rad,
            damping: config.controller.damping_nms_per_rad,
            tau_max: config.robot.tau_max_nm,
            max_step_nm: config.robot.torque_rate_max_nm_per_s / rate,
            lowpass_alpha: wc_dt / (1.0 + wc_dt),
            last_tau: None,
        }
    }

    /// Torque for one cycle, Nm, excluding gravity.
    ///
    /// `q_d`: desired joint positions, rad; `q`, `dq`: measured positions (rad) and velocities
    /// (rad/s); `coriolis`: Coriolis and centrifugal torques at (q, dq), Nm; `last_commanded`:
    /// what the arm reports it applied last cycle (the rate limit is taken against it, as on the
    /// real robot, so a lost command cannot make the next one jump).
    pub fn process(
        &mut self,
        q_d: &[f64; N_JOINTS],
        q: &[f64; N_JOINTS],
        dq: &[f64; N_JOINTS],
        coriolis: &[f64; N_JOINTS],
        last_commanded: &[f64; N_JOINTS],
    ) -> [f64; N_JOINTS] {
        let previous = *self.last_tau.get_or_insert(*last_commanded);
        let mut tau = [0.0; N_JOINTS];
        for i in 0..N_JOINTS {
            let raw = self.stiffness[i] * (q_d[i] - q[i]) - self.damping[i] * dq[i] + coriolis[i];
            let filtered = self.lowpass_alpha * raw + (1.0 - self.lowpass_alpha) * previous[i];
            let step = (filtered - last_commanded[i]).clamp(-self.max_step_nm, self.max_step_nm);
            tau[i] = (last_commanded[i] + step).clamp(-self.tau_max[i], self.tau_max[i]);
        }
        self.last_tau = Some(tau);
        tau
    }

    /// Forgets the filter state (after the arm stopped, say).
    pub fn reset(&mut self) {
        self.last_tau = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law() -> JointImpedance {
        JointImpedance::new(&Config::defaults().unwrap())
    }

    #[test]
    fn zero_error_gives_zero_torque() {
        let q = [0.1, -0.5, 0.2, -2.0, 0.0, 1.5, 0.7];
        assert_eq!(
            law().process(&q, &q, &[0.0; 7], &[0.0; 7], &[0.0; 7]),
            [0.0; 7]
        );
    }

    #[test]
    fn steady_state_is_k_times_error_minus_d_times_velocity() {
        let mut l = law();
        let q_d = [0.001, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let dq = [0.0, 0.01, 0.0, 0.0, 0.0, 0.0, 0.0];
        let mut tau = [0.0; 7];
        for _ in 0..200 {
            tau = l.process(&q_d, &[0.0; 7], &dq, &[0.0; 7], &tau);
        }
        assert!((tau[0] - 0.6).abs() < 1e-9, "{tau:?}");
        assert!((tau[1] + 0.5).abs() < 1e-9, "{tau:?}");
    }

    #[test]
    fn rate_and_torque_limits_hold() {
        let mut l = law();
        let q_d = [10.0; 7];
        let mut tau = [0.0; 7];
        for _ in 0..500 {
            let next = l.process(&q_d, &[0.0; 7], &[0.0; 7], &[0.0; 7], &tau);
            for i in 0..7 {
                assert!(
                    (next[i] - tau[i]).abs() <= 1.0 + 1e-12,
                    "1 Nm per 1 ms cycle"
                );
            }
            tau = next;
        }
        assert_eq!(tau, [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]);
    }
}
