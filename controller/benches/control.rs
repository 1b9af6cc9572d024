//! Per-cycle cost of the controller's safety machinery: one state-machine cycle (continuity,
//! setpoint, following-error and external-torque monitors, the law, the command check) while a
//! grasp runs, one jerk-bounded stop plan, one collision check of a configuration, and the
//! collision check of a whole grasp (the planning thread's share).
//!
//! `cargo bench -p controller --bench control`

use controller::motion::{JointLimits, StopProfile};
use controller::planning::MotionPlanner;
use controller::{Command, ControlStateMachine};
use criterion::{Criterion, criterion_group, criterion_main};
use igrasp_config::Config;
use robot_model::{ArmDynamics, DOF, PANDA};
use shm_types::{ArmState, MotionKind, MotionRequest, Pose};
use std::hint::black_box;

fn control(c: &mut Criterion) {
    let config = Config::defaults().expect("defaults");
    let planner = MotionPlanner::new(&config).expect("planner");
    let grasp = MotionRequest {
        request_id: 1,
        target_in_base: Pose {
            translation_m: [0.5, 0.1, 0.035],
            rotation_xyzw: [1.0, 0.0, 0.0, 0.0],
        },
        gripper_width_m: 0.05,
        speed_fraction: 0.5,
        kind: MotionKind::Grasp as u8,
        ..Default::default()
    };
    let motion = planner.plan(&grasp, &PANDA.ready_q_rad, &[]).expect("plan");
    let task = motion.task.clone();

    // A cycle while the grasp runs: the arm follows the desired state exactly.
    let model = ArmDynamics::new(PANDA.chain().expect("panda"));
    let mut machine = ControlStateMachine::new(&config).expect("machine");
    let mut state = ArmState {
        seq: 1,
        robot_time_ns: 1_000_000,
        q: PANDA.ready_q_rad,
        control_command_success_rate: 1.0,
        ..Default::default()
    };
    machine.process(&state);
    machine.apply(Command::Start(motion));
    c.bench_function("state_machine_cycle", |b| {
        b.iter(|| {
            let d = machine.desired();
            let ddq: [f64; DOF] = core::array::from_fn(|i| (d.dq[i] - state.dq[i]) * 1e3);
            state.tau_measured = model.rnea(&state.q, &state.dq, &ddq, false);
            (state.q, state.dq) = (d.q, d.dq);
            state.seq += 1;
            state.robot_time_ns += 1_000_000;
            black_box(machine.process(black_box(&state)))
        })
    });

    let limits = JointLimits::from_config(&config.robot, 1.0);
    let v0: [f64; DOF] = core::array::from_fn(|i| 0.4 * limits.dq[i]);
    let a0: [f64; DOF] = core::array::from_fn(|i| -0.3 * limits.ddq[i]);
    c.bench_function("stop_profile_plan", |b| {
        b.iter(|| {
            StopProfile::plan(
                black_box(&PANDA.ready_q_rad),
                black_box(&v0),
                black_box(&a0),
                &limits,
            )
        })
    });

    let checker = planner.checker();
    c.bench_function("collision_check_configuration", |b| {
        b.iter(|| checker.check(black_box(&PANDA.ready_q_rad), &[]))
    });
    c.bench_function("collision_check_grasp_task", |b| {
        b.iter(|| checker.check_task(black_box(&task), &[], None, None))
    });
}

criterion_group!(benches, control);
criterion_main!(benches);
