//! The fake arm's dynamics: the Panda's rigid-body model (`controller::model`) with its
//! identified friction. Gravity is compensated, as the real arm does for its controller, so the
//! commanded torques drive `M(q) ddq = tau - c(q, dq) - tau_f(dq)`.

use controller::model::{ArmDynamics, DOF, friction};
use nalgebra::SVector;

/// Advances `q` (rad) and `dq` (rad/s) by `dt_s` under torques `tau` (Nm, gravity excluded),
/// semi-implicit Euler. Allocation-free. Returns false, leaving the state, if the mass matrix
/// is not positive definite (it always is for a valid model).
pub fn step(
    model: &ArmDynamics,
    q: &mut [f64; DOF],
    dq: &mut [f64; DOF],
    tau: &[f64; DOF],
    dt_s: f64,
) -> bool {
    let c = model.coriolis(q, dq);
    let f = friction::torques(dq);
    let rhs = SVector::<f64, DOF>::from_fn(|i, _| tau[i] - c[i] - f[i]);
    let Some(cholesky) = model.mass_matrix(q).cholesky() else {
        return false;
    };
    let ddq = cholesky.solve(&rhs);
    for i in 0..DOF {
        dq[i] += ddq[i] * dt_s;
        q[i] += dq[i] * dt_s;
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use controller::model::panda;

    #[test]
    fn a_torque_on_one_joint_accelerates_by_the_inverse_mass_matrix() {
        let model = ArmDynamics::new(panda().unwrap());
        let q0 = [0.0, -0.78, 0.0, -2.36, 0.0, 1.57, 0.78];
        let (mut q, mut dq) = (q0, [0.0; DOF]);
        let mut tau = [0.0; DOF];
        tau[6] = 0.5;
        assert!(step(&model, &mut q, &mut dq, &tau, 1e-3));
        let expected = model
            .mass_matrix(&q0)
            .cholesky()
            .unwrap()
            .solve(&SVector::<f64, DOF>::from_fn(|i, _| tau[i]));
        for i in 0..DOF {
            assert!((dq[i] - expected[i] * 1e-3).abs() < 1e-12, "joint {i}");
        }
    }

    #[test]
    fn friction_is_zero_at_rest_and_opposes_motion() {
        for i in 0..DOF {
            assert!(friction::torque(i, 0.0).abs() < 1e-15);
            assert!(friction::torque(i, 0.5) > 0.0 && friction::torque(i, -0.5) < 0.0);
        }
    }
}
