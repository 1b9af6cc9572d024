//! Per-call cost of the Panda model on the 1 kHz path: FK + Jacobian + gravity + Coriolis
//! together, the mass matrix, one trajectory sample, and an IK solve from a nearby seed.
//!
//! `cargo bench -p controller --bench model`

use controller::motion::{JointLimits, JointTrajectory};
use criterion::{Criterion, criterion_group, criterion_main};
use igrasp_config::Config;
use robot_model::{ArmDynamics, DOF, IkConfig, PANDA};
use std::hint::black_box;

fn model(c: &mut Criterion) {
    let config = Config::defaults().expect("defaults");
    let dynamics = ArmDynamics::new(PANDA.chain().expect("panda"));
    let chain = dynamics.chain().clone();
    let q: [f64; DOF] = [0.1, -0.6, 0.2, -2.1, 0.1, 1.6, 0.7];
    let dq: [f64; DOF] = [0.2, -0.1, 0.3, 0.1, -0.2, 0.4, 0.1];
    c.bench_function("fk+jacobian+gravity+coriolis", |b| {
        b.iter(|| {
            let frames = chain.forward(black_box(&q));
            let j = chain.jacobian(&frames);
            let g = dynamics.gravity(black_box(&q));
            let cor = dynamics.coriolis(black_box(&q), black_box(&dq));
            black_box((frames, j, g, cor))
        })
    });
    c.bench_function("mass_matrix", |b| {
        b.iter(|| dynamics.mass_matrix(black_box(&q)))
    });
    let traj = JointTrajectory::plan(
        &config.robot.home_q_rad,
        &q,
        &JointLimits::from_config(&config.robot, 1.0),
    )
    .expect("plan");
    c.bench_function("trajectory_sample", |b| {
        b.iter(|| traj.sample(black_box(0.123)))
    });
    let target = chain.forward(&q).tcp;
    let seed: [f64; DOF] = core::array::from_fn(|i| q[i] + 0.01);
    let ik = IkConfig::default();
    c.bench_function("ik_from_nearby_seed", |b| {
        b.iter(|| chain.inverse(black_box(&target), &seed, &config.robot.home_q_rad, &ik))
    });
}

criterion_group!(benches, model);
criterion_main!(benches);
