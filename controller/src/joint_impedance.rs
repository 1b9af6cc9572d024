//! Joint-space impedance: `tau = K (q_d - q) - D (dq - dq_d) + tau_ff` (`tau_ff` the Coriolis
//! and centrifugal torques c(q, dq), and a load carried for the arm), low-passed,
//! rate-limited and saturated: the law of libfranka's joint-impedance example (REFERENCE.md
//! section 5), with the damping on the velocity error so that a moving setpoint is not braked.
//!
//! The rate limit is the robot's (1000 Nm/s, or a tighter configured value) applied over the
//! robot-time step actually measured between two states, never more than one robot cycle: a
//! controller that fell behind must not make up for it with a larger torque step. A torque that
//! is not finite is refused and never enters the filter state.

use igrasp_config::Config;
use robot_model::PANDA;
use shm_types::N_JOINTS;

/// A torque the law refused to produce.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("joint {joint}: commanded torque is not finite")]
pub struct NonFiniteTorque {
    /// Joint index, 1-based.
    pub joint: usize,
}

/// The joint-impedance law with its filter state.
#[derive(Debug, Clone)]
pub struct JointImpedance {
    /// Stiffness K, Nm/rad.
    stiffness: [f64; N_JOINTS],
    /// Damping D, Nm s/rad.
    damping: [f64; N_JOINTS],
    /// Torque limits, Nm.
    tau_max: [f64; N_JOINTS],
    /// Largest torque rate, Nm/s.
    rate_max_nm_per_s: f64,
    /// First-order low-pass weight of the new value, in (0, 1].
    lowpass_alpha: f64,
    /// Last commanded torque, Nm (None before the first command or after a reset).
    last_tau: Option<[f64; N_JOINTS]>,
    /// Fraction of the stiffness in force, in (0, 1] (1: the configured gains).
    compliance: f64,
}

impl JointImpedance {
    /// Gains and limits from the configuration (whose robot limits are at most the hardware's).
    pub fn new(config: &Config) -> Self {
        let wc_dt = std::f64::consts::TAU * config.controller.lowpass_cutoff_hz * period_s();
        Self {
            stiffness: config.controller.stiffness_nm_per_rad,
            damping: config.controller.damping_nms_per_rad,
            tau_max: config.robot.tau_max_nm,
            rate_max_nm_per_s: config.robot.torque_rate_max_nm_per_s,
            lowpass_alpha: wc_dt / (1.0 + wc_dt),
            last_tau: None,
            compliance: 1.0,
        }
    }

    /// Holds with `fraction` of the configured stiffness (clamped into (0, 1]) and the damping
    /// scaled by its square root, so the damping ratio stays the configured one: a compliant
    /// hold a person can push away. 1 restores the configured gains.
    pub fn set_compliance(&mut self, fraction: f64) {
        self.compliance = fraction.clamp(f64::MIN_POSITIVE, 1.0);
    }

    /// The fraction of the stiffness in force.
    pub fn compliance(&self) -> f64 {
        self.compliance
    }

    /// Largest torque change allowed over `dt_ns` of robot time, Nm.
    pub fn max_step_nm(&self, dt_ns: u64) -> f64 {
        self.rate_max_nm_per_s * dt_ns.min(PANDA.interface.control_period_ns) as f64 * 1e-9
    }

    /// Torque limits, Nm.
    pub fn tau_max(&self) -> &[f64; N_JOINTS] {
        &self.tau_max
    }

    /// Torque for one cycle, Nm, excluding gravity.
    ///
    /// `q_d`: desired joint positions, rad; `q`: measured positions, rad; `dq`: velocity error,
    /// measured minus desired (rad/s; the measured velocity when holding still), so a moving
    /// setpoint is tracked rather than braked; `feedforward`: Coriolis and centrifugal torques at
    /// (q, dq), and the torques that carry a load the arm does not carry itself, Nm; `last_commanded`:
    /// what the arm reports it applied last cycle (the rate limit is taken against it, as on the
    /// real robot, so a lost command cannot make the next one jump); `dt_ns`: robot time since
    /// the previous state, ns.
    pub fn process(
        &mut self,
        q_d: &[f64; N_JOINTS],
        q: &[f64; N_JOINTS],
        dq: &[f64; N_JOINTS],
        feedforward: &[f64; N_JOINTS],
        last_commanded: &[f64; N_JOINTS],
        dt_ns: u64,
    ) -> Result<[f64; N_JOINTS], NonFiniteTorque> {
        let previous = self.last_tau.unwrap_or(*last_commanded);
        let max_step = self.max_step_nm(dt_ns);
        let (k, d) = (self.compliance, self.compliance.sqrt());
        let mut tau = [0.0; N_JOINTS];
        for i in 0..N_JOINTS {
            let raw = k * self.stiffness[i] * (q_d[i] - q[i]) - d * self.damping[i] * dq[i]
                + feedforward[i];
            // An infinity would be clamped into a plausible torque: refuse it before the clamps.
            if !raw.is_finite() {
                return Err(NonFiniteTorque { joint: i + 1 });
            }
            let filtered = self.lowpass_alpha * raw + (1.0 - self.lowpass_alpha) * previous[i];
            let step = (filtered - last_commanded[i]).clamp(-max_step, max_step);
            tau[i] = (last_commanded[i] + step).clamp(-self.tau_max[i], self.tau_max[i]);
        }
        self.last_tau = Some(tau);
        Ok(tau)
    }

    /// Forgets the filter state: the next command starts from what the arm last applied.
    pub fn reset(&mut self) {
        self.last_tau = None;
    }
}

fn period_s() -> f64 {
    PANDA.interface.control_period_ns as f64 * 1e-9
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: u64 = PANDA.interface.control_period_ns;

    fn law() -> JointImpedance {
        JointImpedance::new(&Config::defaults().unwrap())
    }

    #[test]
    fn zero_error_gives_zero_torque() {
        let q = [0.1, -0.5, 0.2, -2.0, 0.0, 1.5, 0.7];
        assert_eq!(
            law().process(&q, &q, &[0.0; 7], &[0.0; 7], &[0.0; 7], DT),
            Ok([0.0; 7])
        );
    }

    #[test]
    fn steady_state_is_k_times_error_minus_d_times_velocity() {
        let mut l = law();
        let q_d = [0.001, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let dq = [0.0, 0.01, 0.0, 0.0, 0.0, 0.0, 0.0];
        let mut tau = [0.0; 7];
        for _ in 0..200 {
            tau = l
                .process(&q_d, &[0.0; 7], &dq, &[0.0; 7], &tau, DT)
                .unwrap();
        }
        assert!((tau[0] - 0.6).abs() < 1e-9, "{tau:?}");
        assert!((tau[1] + 0.5).abs() < 1e-9, "{tau:?}");
    }

    #[test]
    fn a_compliant_hold_scales_the_stiffness_and_the_damping_by_its_square_root() {
        let mut l = law();
        l.set_compliance(0.1);
        let q_d = [0.01, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let dq = [0.0, 0.01, 0.0, 0.0, 0.0, 0.0, 0.0];
        let mut tau = [0.0; 7];
        for _ in 0..200 {
            tau = l
                .process(&q_d, &[0.0; 7], &dq, &[0.0; 7], &tau, DT)
                .unwrap();
        }
        assert!((tau[0] - 0.6).abs() < 1e-9, "{tau:?}");
        assert!((tau[1] + 0.5 * 0.1f64.sqrt()).abs() < 1e-9, "{tau:?}");
        l.set_compliance(1.0);
        assert_eq!(l.compliance(), 1.0);
    }

    #[test]
    fn rate_and_torque_limits_hold() {
        let mut l = law();
        let q_d = [10.0; 7];
        let mut tau = [0.0; 7];
        for _ in 0..500 {
            let next = l
                .process(&q_d, &[0.0; 7], &[0.0; 7], &[0.0; 7], &tau, DT)
                .unwrap();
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

    #[test]
    fn the_step_follows_robot_time_and_never_exceeds_one_cycle() {
        let l = law();
        assert!((l.max_step_nm(DT / 2) - 0.5).abs() < 1e-12);
        assert!(
            (l.max_step_nm(50 * DT) - 1.0).abs() < 1e-12,
            "a stall buys no larger step"
        );
        assert_eq!(l.max_step_nm(0), 0.0);
    }

    #[test]
    fn a_non_finite_torque_is_refused_and_not_remembered() {
        let mut l = law();
        let q = [0.0; 7];
        let mut coriolis = [0.0; 7];
        coriolis[2] = f64::INFINITY;
        assert_eq!(
            l.process(&q, &q, &[0.0; 7], &coriolis, &[0.0; 7], DT),
            Err(NonFiniteTorque { joint: 3 })
        );
        coriolis[2] = 0.0;
        // The filter did not keep the infinity: the next cycle is an ordinary one.
        assert_eq!(
            l.process(&q, &q, &[0.0; 7], &coriolis, &[0.0; 7], DT),
            Ok([0.0; 7])
        );
    }
}
