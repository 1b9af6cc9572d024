//! Cost of one 1 ms step of the Panda in rapier3d (the arm alone, seven joint torques applied).
//!
//! `cargo bench -p sim --bench rapier_arm`

use controller::model::{PANDA_URDF, READY_Q};
use criterion::{Criterion, criterion_group, criterion_main};
use sim::rapier_arm::RapierArm;
use std::hint::black_box;

fn step(c: &mut Criterion) {
    let mut arm = RapierArm::new(PANDA_URDF, &READY_Q).expect("arm");
    let tau = [0.5, -0.3, 0.2, 0.4, -0.1, 0.05, 0.02];
    c.bench_function("rapier_arm/step", |b| {
        b.iter(|| {
            arm.step(black_box(&tau));
            black_box(arm.q())
        })
    });
}

criterion_group!(benches, step);
criterion_main!(benches);
