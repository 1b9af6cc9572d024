//! The fake arm's dynamics: each joint a rotor with a constant effective inertia and the Panda's
//! identified friction (Gaz et al. 2019, REFERENCE.md section 4). Gravity is compensated, as the
//! real arm does for its controller. A coupled rigid-body model replaces this with issue 4.

use shm_types::N_JOINTS;

/// Effective inertia of each joint about its axis, kg m^2 (Panda at the ready pose, rounded).
pub const EFFECTIVE_INERTIA_KG_M2: [f64; N_JOINTS] = [0.6, 0.9, 0.35, 0.35, 0.08, 0.08, 0.05];

const FRICTION_P1: [f64; N_JOINTS] = [0.54615, 0.87224, 0.64068, 1.2794, 0.83904, 0.30301, 0.56489];
const FRICTION_P2: [f64; N_JOINTS] = [5.1181, 9.0657, 10.136, 5.5903, 8.3469, 17.133, 10.336];
const FRICTION_P3: [f64; N_JOINTS] = [
    0.039533, 0.025882, -0.04607, 0.036194, 0.026226, -0.021047, 0.0035526,
];

/// Friction torque of joint `i` at velocity `dq` (rad/s), Nm; zero at rest.
pub fn friction_nm(i: usize, dq: f64) -> f64 {
    let sigmoid = |x: f64| 1.0 / (1.0 + (-x).exp());
    let (p1, p2, p3) = (FRICTION_P1[i], FRICTION_P2[i], FRICTION_P3[i]);
    p1 * sigmoid(p2 * (dq + p3)) - p1 * sigmoid(p2 * p3)
}

/// Advances `q` (rad) and `dq` (rad/s) by `dt_s` under torques `tau` (Nm, gravity excluded),
/// semi-implicit Euler.
pub fn step(q: &mut [f64; N_JOINTS], dq: &mut [f64; N_JOINTS], tau: &[f64; N_JOINTS], dt_s: f64) {
    for i in 0..N_JOINTS {
        let ddq = (tau[i] - friction_nm(i, dq[i])) / EFFECTIVE_INERTIA_KG_M2[i];
        dq[i] += ddq * dt_s;
        q[i] += dq[i] * dt_s;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn friction_is_zero_at_rest_and_opposes_motion() {
        for i in 0..N_JOINTS {
            assert!(friction_nm(i, 0.0).abs() < 1e-15);
            assert!(friction_nm(i, 0.5) > 0.0 && friction_nm(i, -0.5) < 0.0);
        }
    }

    #[test]
    fn constant_torque_accelerates_by_inverse_inertia() {
        let (mut q, mut dq) = ([0.0; N_JOINTS], [0.0; N_JOINTS]);
        let tau = [0.06; N_JOINTS];
        step(&mut q, &mut dq, &tau, 1e-3);
        for i in 0..N_JOINTS {
            assert!((dq[i] - 0.06 / EFFECTIVE_INERTIA_KG_M2[i] * 1e-3).abs() < 1e-12);
        }
    }
}
