//! Cost of one 1 ms cycle of the fake arm: the Panda alone in rapier3d, then the whole
//! `FakeArm` cycle (reflex checks, hand, state) on each engine, the rapier one with the default
//! scene's table and objects in the world.
//!
//! `cargo bench -p sim --bench rapier_arm`

use criterion::{Criterion, criterion_group, criterion_main};
use igrasp_config::{ArmEngineKind, Config};
use robot_model::PANDA;
use shm_types::TorqueCommand;
use sim::rapier_arm::RapierArm;
use sim::{FakeArm, Scene};
use std::hint::black_box;

fn step(c: &mut Criterion) {
    let mut arm = RapierArm::new(PANDA.urdf, &PANDA.ready_q_rad).expect("arm");
    let tau = [0.5, -0.3, 0.2, 0.4, -0.1, 0.05, 0.02];
    c.bench_function("rapier_arm/step", |b| {
        b.iter(|| {
            arm.step(black_box(&tau));
            black_box(arm.q())
        })
    });
}

/// A whole cycle: the command answering the last state, holding zero torque.
fn fake_arm_cycle(c: &mut Criterion) {
    let scene = Scene::default_scene().expect("scene");
    for (name, engine) in [
        ("fake_arm/cycle/rapier_with_scene", ArmEngineKind::Rapier),
        ("fake_arm/cycle/model", ArmEngineKind::Model),
    ] {
        let mut config = Config::defaults().expect("config");
        config.sim.arm_engine = engine;
        let mut arm = FakeArm::new(&config, PANDA.urdf, &scene).expect("arm");
        let mut state = arm.state();
        c.bench_function(name, |b| {
            b.iter(|| {
                let command = TorqueCommand {
                    state_seq: state.seq,
                    published_ns: 0,
                    tau: [0.0; 7],
                };
                state = arm.step(Some(black_box(&command)));
                black_box(state.q)
            })
        });
    }
}

criterion_group!(benches, step, fake_arm_cycle);
criterion_main!(benches);
