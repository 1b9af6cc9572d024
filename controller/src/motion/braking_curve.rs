//! One joint's jerk-limited braking curve: from velocity v0 and acceleration a0 to rest with a
//! trapezoidal deceleration, the shape that stops fastest within an acceleration bound `A` and a
//! jerk bound `J` (an S-curve):
//!
//! ```text
//!   phase 1, t1: jerk +-J takes the acceleration from a0 to -D
//!   phase 2, t2: constant deceleration D
//!   phase 3, t3 = D / J: jerk +J takes it back to 0 exactly when the velocity reaches 0
//! ```
//!
//! With the plateau `D` at its largest (`A`, or less when the joint is too slow to reach it) the
//! curve is the joint's fastest stop; a smaller `D` stretches it, which is how several joints are
//! made to stop together. Written for v0 >= 0; a joint moving the other way is mirrored.

/// Bisection steps when stretching a curve to a duration (resolution far below 1 us).
const BISECTION_STEPS: u32 = 80;

/// A planned braking curve of one joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrakingCurve {
    /// +1 or -1: the curve is planned for `sign * v0 >= 0`.
    sign: f64,
    v0: f64,
    a0: f64,
    /// Jerk of phase 1, rad/s^3 (+-J).
    j1: f64,
    jerk: f64,
    plateau: f64,
    t1: f64,
    t2: f64,
    t3: f64,
}

/// Phase durations for plateau `d`, or `None` when the plateau cannot be held (t2 < 0).
fn phases(v0: f64, a0: f64, d: f64, jerk: f64) -> Option<(f64, f64, f64, f64)> {
    let t1 = (a0 + d).abs() / jerk;
    let j1 = if a0 > -d { -jerk } else { jerk };
    let v1 = v0 + 0.5 * (a0 - d) * t1;
    let t3 = d / jerk;
    let t2 = (v1 - 0.5 * d * t3) / d;
    (t2 >= -1e-12).then_some((j1, t1, t2.max(0.0), t3))
}

impl BrakingCurve {
    /// The fastest braking curve from (v0, a0) within |a| <= `acc`, |jerk| <= `jerk`, or `None`
    /// when this shape does not apply: a joint that is already braking so hard that its velocity
    /// would cross zero before its acceleration is back to zero.
    pub fn fastest(v0: f64, a0: f64, acc: f64, jerk: f64) -> Option<Self> {
        let sign = if v0 < 0.0 { -1.0 } else { 1.0 };
        let (v0, a0) = (sign * v0, sign * a0);
        if v0 == 0.0 && a0 == 0.0 {
            // At rest already: a curve of zero length that stays there.
            return Some(Self {
                sign,
                v0,
                a0,
                j1: 0.0,
                jerk,
                plateau: 0.0,
                t1: 0.0,
                t2: 0.0,
                t3: 0.0,
            });
        }
        if a0 < 0.0 && v0 < a0 * a0 / (2.0 * jerk) {
            return None;
        }
        // The largest plateau that can still be held: A, or the triangular profile's peak.
        let triangle = (jerk * v0 + 0.5 * a0 * a0).sqrt();
        let d = acc.min(triangle).max(1e-12);
        let (j1, t1, t2, t3) = phases(v0, a0, d, jerk)?;
        Some(Self {
            sign,
            v0,
            a0,
            j1,
            jerk,
            plateau: d,
            t1,
            t2,
            t3,
        })
    }

    /// Duration, s.
    pub fn duration_s(&self) -> f64 {
        self.t1 + self.t2 + self.t3
    }

    /// The same stop stretched to `duration_s` (no shorter than it is) by a smaller plateau.
    pub fn stretched(&self, duration_s: f64) -> Self {
        if duration_s <= self.duration_s() {
            return *self;
        }
        let (mut lo, mut hi) = (0.0, self.plateau);
        let mut best = *self;
        for _ in 0..BISECTION_STEPS {
            let d = 0.5 * (lo + hi);
            match phases(self.v0, self.a0, d, self.jerk) {
                Some((j1, t1, t2, t3)) if t1 + t2 + t3 >= duration_s => {
                    lo = d;
                    best = Self {
                        j1,
                        plateau: d,
                        t1,
                        t2,
                        t3,
                        ..*self
                    };
                }
                _ => hi = d,
            }
        }
        best
    }

    /// Peak |velocity| along the curve, rad/s (above v0 only while a positive a0 decays).
    pub fn peak_velocity(&self) -> f64 {
        let rise = if self.a0 > 0.0 {
            self.a0 * self.a0 / (2.0 * self.jerk)
        } else {
            0.0
        };
        self.v0 + rise
    }

    /// Displacement, velocity and acceleration `t` s into the stop (rest from the end on).
    pub fn sample(&self, t: f64) -> (f64, f64, f64) {
        let t = t.clamp(0.0, self.duration_s());
        let (a0, v0, j1, d, j) = (self.a0, self.v0, self.j1, self.plateau, self.jerk);
        // Phase 1.
        let p1 = |t: f64| {
            (
                v0 * t + a0 * t * t / 2.0 + j1 * t * t * t / 6.0,
                v0 + a0 * t + j1 * t * t / 2.0,
                a0 + j1 * t,
            )
        };
        let (x1, v1, _) = p1(self.t1);
        // Phase 2.
        let p2 = |t: f64| (x1 + v1 * t - d * t * t / 2.0, v1 - d * t, -d);
        let (x2, v2, _) = p2(self.t2);
        // Phase 3.
        let p3 = |t: f64| {
            (
                x2 + v2 * t - d * t * t / 2.0 + j * t * t * t / 6.0,
                v2 - d * t + j * t * t / 2.0,
                -d + j * t,
            )
        };
        let (x, v, a) = if t < self.t1 {
            p1(t)
        } else if t < self.t1 + self.t2 {
            p2(t - self.t1)
        } else {
            p3(t - self.t1 - self.t2)
        };
        (self.sign * x, self.sign * v, self.sign * a)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn from_full_speed_it_stops_in_v_over_a_plus_a_over_j() {
        let (v0, acc, jerk) = (2.175, 7.5, 3750.0);
        let c = BrakingCurve::fastest(v0, 0.0, acc, jerk).unwrap();
        let expected = v0 / acc + acc / jerk;
        assert!(
            (c.duration_s() - expected).abs() < 1e-12,
            "{}",
            c.duration_s()
        );
        let (x, v, a) = c.sample(c.duration_s());
        assert!(v.abs() < 1e-9 && a.abs() < 1e-9);
        // About v0^2 / 2A: half the cubic Hermite stop's 0.75 v0^2 / A, and a third shorter.
        assert!((x - v0 * expected / 2.0).abs() < 1e-3, "{x}");
    }

    #[test]
    fn a_slow_joint_gets_a_triangular_profile_and_stretching_keeps_it_at_rest() {
        let c = BrakingCurve::fastest(-0.01, 0.0, 15.0, 7500.0).unwrap();
        assert!(c.plateau < 15.0);
        let long = c.stretched(0.5);
        assert!(
            (long.duration_s() - 0.5).abs() < 1e-6,
            "{}",
            long.duration_s()
        );
        let (_, v, a) = long.sample(0.5);
        assert!(v.abs() < 1e-9 && a.abs() < 1e-9);
        assert!(long.sample(0.1).1 < 0.0, "still moving the way it went");
    }

    #[test]
    fn a_joint_about_to_reverse_is_left_to_the_fallback() {
        assert!(BrakingCurve::fastest(0.001, -10.0, 15.0, 7500.0).is_none());
    }
}
