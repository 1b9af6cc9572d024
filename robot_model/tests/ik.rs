//! Inverse kinematics round trip on 1000 random reachable poses, and unreachable poses reported
//! as such.

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robot_model::{DOF, IkConfig, PANDA};

#[test]
fn round_trip_on_1000_random_reachable_poses() {
    let chain = PANDA.chain().unwrap();
    let config = IkConfig::default();
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let mut worst_iterations = 0;
    for k in 0..1000 {
        // A reachable pose: the TCP of a random configuration inside the limits (margin 0.05 rad).
        let q_true: [f64; DOF] = core::array::from_fn(|i| {
            rng.random_range(chain.joints[i].lower + 0.05..chain.joints[i].upper - 0.05)
        });
        let target = chain.forward(&q_true).tcp;
        // Seed: a configuration near the truth, as in tracking (the previous sample), half the
        // time; the ready pose otherwise.
        let seed: [f64; DOF] = if k % 2 == 0 {
            core::array::from_fn(|i| q_true[i] + rng.random_range(-0.2..0.2))
        } else {
            PANDA.ready_q_rad
        };
        let solution = chain
            .inverse(&target, &seed, &PANDA.ready_q_rad, &config)
            .unwrap_or_else(|e| panic!("pose {k}: {e}"));
        let reached = chain.forward(&solution.q).tcp;
        let dp = (reached.translation.vector - target.translation.vector).norm();
        let dr = reached.rotation.angle_to(&target.rotation);
        assert!(dp < 1e-4 && dr < 1e-4, "pose {k}: {dp} m, {dr} rad");
        assert!(
            chain.limit_violation(&solution.q).is_none(),
            "pose {k}: limits"
        );
        worst_iterations = worst_iterations.max(solution.iterations);
    }
    assert!(
        worst_iterations <= (2 + config.restarts) * config.max_iterations,
        "bounded: {worst_iterations}"
    );
}

#[test]
fn unreachable_poses_are_reported_not_approximated() {
    let chain = PANDA.chain().unwrap();
    let config = IkConfig::default();
    for target in [
        Isometry3::from_parts(Translation3::new(1.5, 0.0, 0.5), UnitQuaternion::identity()),
        Isometry3::from_parts(Translation3::new(0.0, 0.0, 1.6), UnitQuaternion::identity()),
    ] {
        let e = chain
            .inverse(&target, &PANDA.ready_q_rad, &PANDA.ready_q_rad, &config)
            .unwrap_err();
        assert!(e.position_error_m > 0.1, "{e}");
        assert!(e.to_string().starts_with("pose unreachable"));
    }
}
