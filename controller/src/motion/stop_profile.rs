//! A jerk-bounded stop: from any desired state (q0, v0, a0) to rest, all joints together.
//!
//! Normally every joint brakes on its jerk-limited S-curve ([`BrakingCurve`]: trapezoidal
//! deceleration at the robot's acceleration and jerk limits), the slowest joint sets the common
//! duration, and the others are stretched to it by a lower plateau. When that shape does not
//! apply to some joint (one already braking so hard its velocity would cross zero first) or
//! would exceed a velocity limit, the stop falls back to a smooth curve that always does:
//!
//! each joint's velocity follows the cubic Hermite curve from (v0, a0) to (0, 0) over the common
//! duration `T`: `v(tau) = v0 h00(tau) + a0 T h10(tau)` with `h00 = 2 tau^3 - 3 tau^2 + 1` and
//! `h10 = tau^3 - 2 tau^2 + tau`, tau = t / T. Acceleration starts at a0 (continuous with the
//! motion being stopped) and jerk is bounded, so the switch to a stop is within the robot's jerk
//! limit across the 1 ms step. `T` is the shortest duration on a 3 % grid for which every
//! joint's exact peak velocity, acceleration and jerk are within the limits; a quintic joint
//! move (proportional v0 and a0 across joints) therefore stops on its own joint-space line.

use super::braking_curve::BrakingCurve;
use super::joint_trajectory::{JointLimits, JointSample};
use robot_model::DOF;

/// The S-curves use this fraction of the jerk limit: the rest absorbs the step between the
/// acceleration a stop starts from (measured, after a fault) and the one the arm really had.
const S_CURVE_JERK_FRACTION: f64 = 0.98;
/// Grid factor of the duration search.
const GROWTH: f64 = 1.03;
/// Shortest duration tried, s.
const SHORTEST_S: f64 = 1e-3;
/// Longest duration tried, s (about 9 s); a stop that needs more uses this and is reported as
/// not within its limits by [`StopProfile::within_limits`].
const STEPS: u32 = 300;

/// A planned stop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StopProfile {
    q0: [f64; DOF],
    v0: [f64; DOF],
    a0: [f64; DOF],
    duration_s: f64,
    within_limits: bool,
    /// The S-curves of every joint, when they apply.
    curves: Option<[BrakingCurve; DOF]>,
}

/// Peak |v|, |a|, |jerk| of one joint's stop over tau in [0, 1] (exact: a is quadratic and jerk
/// linear in tau, and v peaks where a vanishes).
fn peaks(v0: f64, a0: f64, t: f64) -> (f64, f64, f64) {
    let v = |tau: f64| {
        let (t2, t3) = (tau * tau, tau * tau * tau);
        v0 * (2.0 * t3 - 3.0 * t2 + 1.0) + a0 * t * (t3 - 2.0 * t2 + tau)
    };
    // a(tau) = A tau^2 + B tau + C
    let (qa, qb, qc) = (6.0 * v0 / t + 3.0 * a0, -6.0 * v0 / t - 4.0 * a0, a0);
    let a = |tau: f64| (qa * tau + qb) * tau + qc;
    let mut v_peak = v(0.0).abs().max(v(1.0).abs());
    let mut a_peak = a(0.0).abs().max(a(1.0).abs());
    if qa.abs() > 1e-300 {
        let vertex = -qb / (2.0 * qa);
        if (0.0..=1.0).contains(&vertex) {
            a_peak = a_peak.max(a(vertex).abs());
        }
        let disc = qb * qb - 4.0 * qa * qc;
        if disc >= 0.0 {
            let root = disc.sqrt();
            for tau in [(-qb - root) / (2.0 * qa), (-qb + root) / (2.0 * qa)] {
                if (0.0..=1.0).contains(&tau) {
                    v_peak = v_peak.max(v(tau).abs());
                }
            }
        }
    } else if qb.abs() > 1e-300 {
        let tau = -qc / qb;
        if (0.0..=1.0).contains(&tau) {
            v_peak = v_peak.max(v(tau).abs());
        }
    }
    let j0 = -6.0 * v0 / (t * t) - 4.0 * a0 / t;
    let j1 = 6.0 * v0 / (t * t) + 2.0 * a0 / t;
    (v_peak, a_peak, j0.abs().max(j1.abs()))
}

impl StopProfile {
    /// The stop from desired positions `q0` (rad), velocities `v0` (rad/s) and accelerations
    /// `a0` (rad/s^2), within `limits` (dq, ddq, jerk; positions are not checked: a stop goes
    /// where its momentum takes it). Allocation-free and bounded: at most a few hundred
    /// evaluations of closed forms.
    pub fn plan(q0: &[f64; DOF], v0: &[f64; DOF], a0: &[f64; DOF], limits: &JointLimits) -> Self {
        let at_rest = v0.iter().chain(a0).all(|x| x.abs() < 1e-12);
        let mut profile = Self {
            q0: *q0,
            v0: *v0,
            a0: *a0,
            duration_s: 0.0,
            within_limits: true,
            curves: None,
        };
        if at_rest {
            return profile;
        }
        if let Some(curves) = Self::s_curves(v0, a0, limits) {
            profile.duration_s = curves
                .iter()
                .map(BrakingCurve::duration_s)
                .fold(0.0, f64::max);
            profile.curves = Some(curves);
            return profile;
        }
        let fits = |t: f64| {
            (0..DOF).all(|i| {
                let (v, a, j) = peaks(v0[i], a0[i], t);
                let slack = 1.0 + 1e-9;
                v <= limits.dq[i] * slack
                    && a <= limits.ddq[i] * slack
                    && j <= limits.jerk[i] * slack
            })
        };
        let mut t = SHORTEST_S;
        for _ in 0..STEPS {
            if fits(t) {
                profile.duration_s = t;
                return profile;
            }
            t *= GROWTH;
        }
        profile.duration_s = t;
        profile.within_limits = false;
        profile
    }

    /// Every joint on its S-curve, stretched to the slowest one; `None` when the shape does
    /// not apply to some joint or its velocity would exceed the limit.
    fn s_curves(
        v0: &[f64; DOF],
        a0: &[f64; DOF],
        limits: &JointLimits,
    ) -> Option<[BrakingCurve; DOF]> {
        let mut fastest = [None; DOF];
        for i in 0..DOF {
            fastest[i] = Some(BrakingCurve::fastest(
                v0[i],
                a0[i],
                limits.ddq[i],
                limits.jerk[i] * S_CURVE_JERK_FRACTION,
            )?);
        }
        let fastest = fastest.map(|c| c.expect("every joint was planned"));
        let duration = fastest
            .iter()
            .map(BrakingCurve::duration_s)
            .fold(0.0, f64::max);
        let curves = fastest.map(|c| c.stretched(duration));
        let fits = (0..DOF).all(|i| {
            curves[i].peak_velocity() <= limits.dq[i] && a0[i].abs() <= limits.ddq[i] * (1.0 + 1e-9)
        });
        // Every joint must end together (within a microsecond) for the stop to be one motion.
        let together = curves
            .iter()
            .all(|c| (c.duration_s() - duration).abs() < 1e-6 || c.duration_s() < 1e-9);
        // (A joint at rest from the start keeps its zero-length curve: it stays at rest.)
        (fits && together).then_some(curves)
    }

    /// Whether the stop is on the robot's S-curves (false: on the fallback curve).
    pub fn on_s_curves(&self) -> bool {
        self.curves.is_some()
    }

    /// Duration, s.
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    /// Whether the stop keeps every joint within the limits it was planned with (false only
    /// when the starting state itself was beyond them).
    pub fn within_limits(&self) -> bool {
        self.within_limits
    }

    /// Where the arm comes to rest, rad.
    pub fn rest(&self) -> [f64; DOF] {
        self.sample(self.duration_s).q
    }

    /// The desired state `t` s after the stop began (at rest from `duration_s` on).
    pub fn sample(&self, t: f64) -> JointSample {
        if let Some(curves) = &self.curves {
            let s = curves.map(|c| c.sample(t));
            return JointSample {
                q: core::array::from_fn(|i| self.q0[i] + s[i].0),
                dq: core::array::from_fn(|i| s[i].1),
                ddq: core::array::from_fn(|i| s[i].2),
            };
        }
        let big_t = self.duration_s;
        if big_t <= 0.0 {
            return JointSample {
                q: self.q0,
                dq: [0.0; DOF],
                ddq: [0.0; DOF],
            };
        }
        let tau = (t / big_t).clamp(0.0, 1.0);
        let (t2, t3, t4) = (tau * tau, tau * tau * tau, tau * tau * tau * tau);
        let h00 = 2.0 * t3 - 3.0 * t2 + 1.0;
        let h10 = t3 - 2.0 * t2 + tau;
        let dh00 = 6.0 * t2 - 6.0 * tau;
        let dh10 = 3.0 * t2 - 4.0 * tau + 1.0;
        // Integrals of h00 and h10 from 0 to tau.
        let ih00 = t4 / 2.0 - t3 + tau;
        let ih10 = t4 / 4.0 - 2.0 * t3 / 3.0 + t2 / 2.0;
        JointSample {
            q: core::array::from_fn(|i| {
                self.q0[i] + big_t * (self.v0[i] * ih00 + self.a0[i] * big_t * ih10)
            }),
            dq: core::array::from_fn(|i| self.v0[i] * h00 + self.a0[i] * big_t * h10),
            ddq: core::array::from_fn(|i| self.v0[i] / big_t * dh00 + self.a0[i] * dh10),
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
    fn at_rest_is_already_stopped() {
        let q = [0.1; DOF];
        let p = StopProfile::plan(&q, &[0.0; DOF], &[0.0; DOF], &limits());
        assert_eq!(p.duration_s(), 0.0);
        assert_eq!(p.rest(), q);
    }

    #[test]
    fn a_joint_at_full_speed_stops_on_its_s_curve() {
        let l = limits();
        let mut v0 = [0.0; DOF];
        v0[1] = l.dq[1];
        let p = StopProfile::plan(&[0.0; DOF], &v0, &[0.0; DOF], &l);
        assert!(p.on_s_curves());
        // Trapezoidal deceleration at the limits: T = v0 / ddq + ddq / jerk, about v0 T / 2
        // travelled (the cubic fallback would need 1.5 v0 / ddq and 0.75 v0^2 / ddq).
        let expected = l.dq[1] / l.ddq[1] + l.ddq[1] / (S_CURVE_JERK_FRACTION * l.jerk[1]);
        assert!(
            (p.duration_s() - expected).abs() < 1e-9,
            "{}",
            p.duration_s()
        );
        assert!((p.rest()[1] - v0[1] * expected / 2.0).abs() < 1e-3);
        assert!(
            p.rest()
                .iter()
                .enumerate()
                .all(|(i, q)| i == 1 || *q == 0.0)
        );
        within(&p, &v0, &[0.0; DOF], &l).unwrap();
    }

    #[test]
    fn a_joint_about_to_reverse_takes_the_fallback_which_also_holds_the_limits() {
        let l = limits();
        let mut v0 = [0.0; DOF];
        let mut a0 = [0.0; DOF];
        (v0[0], a0[0]) = (0.001, -0.9 * l.ddq[0]);
        (v0[3], a0[3]) = (0.8, 0.0);
        let p = StopProfile::plan(&[0.0; DOF], &v0, &a0, &l);
        assert!(!p.on_s_curves() && p.within_limits());
        within(&p, &v0, &a0, &l).unwrap();
    }

    /// Samples `p` every 1 ms: starts at (v0, a0), never beyond dq, ddq, jerk, ends at rest.
    fn within(
        p: &StopProfile,
        v0: &[f64; DOF],
        a0: &[f64; DOF],
        l: &JointLimits,
    ) -> Result<(), String> {
        let dt = 1e-3;
        let steps = (p.duration_s() / dt).ceil() as usize + 2;
        let mut previous = p.sample(0.0);
        if previous.dq != *v0 || (0..DOF).any(|i| (previous.ddq[i] - a0[i]).abs() > 1e-9) {
            return Err(format!("starts at {previous:?}"));
        }
        for k in 1..=steps {
            let s = p.sample(k as f64 * dt);
            for i in 0..DOF {
                let jerk = (s.ddq[i] - previous.ddq[i]) / dt;
                if s.dq[i].abs() > l.dq[i] * (1.0 + 1e-9)
                    || s.ddq[i].abs() > l.ddq[i] * (1.0 + 1e-9)
                    || jerk.abs() > l.jerk[i] * (1.0 + 1e-6)
                {
                    return Err(format!("step {k} joint {i}: {s:?}, jerk {jerk}"));
                }
            }
            previous = s;
        }
        if previous
            .dq
            .iter()
            .chain(&previous.ddq)
            .any(|x| x.abs() > 1e-9)
        {
            return Err(format!("not at rest: {previous:?}"));
        }
        Ok(())
    }

    proptest! {
        #[test]
        fn stops_within_dq_ddq_jerk_from_any_reachable_state(
            v in prop::array::uniform7(-1.0f64..1.0),
            a in prop::array::uniform7(-1.0f64..1.0),
            speed in 0.05f64..0.7,
        ) {
            let l = limits();
            let v0: [f64; DOF] = core::array::from_fn(|i| v[i] * speed * l.dq[i]);
            let a0: [f64; DOF] = core::array::from_fn(|i| a[i] * speed * l.ddq[i]);
            let p = StopProfile::plan(&[0.0; DOF], &v0, &a0, &l);
            prop_assert!(p.within_limits());
            if let Err(e) = within(&p, &v0, &a0, &l) {
                prop_assert!(false, "{}", e);
            }
        }
    }
}
