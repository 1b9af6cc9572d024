//! The 1 kHz path allocates nothing of its own after start-up, while executing a planned
//! motion too. Counted per thread with a global
//! allocator (counts, not times), over real iceoryx2 shared memory.
//!
//! iceoryx2 0.10 heap-allocates one reference-counted handle per loaned sample (its
//! `ChunkMutSharedState`), freed on send; receiving allocates nothing. The tests pin that
//! exactly: a cycle's allocations are its sends and nothing else, so any allocation our code adds,
//! and any change upstream, fails them.

use controller::ControlLoop;
use igrasp_config::Config;
use igrasp_tests::counting_allocator::{CountingAllocator, allocations};
use igrasp_tests::harness::unique_prefix;
use shm_types::ipc::Ipc;
use shm_types::{ArmState, Gate, TorqueCommand};
use sim::FakeArm;

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

const CYCLES: u64 = 2000;

#[test]
fn fake_arm_gate_and_control_law_allocate_nothing() {
    let config = Config::defaults().unwrap();
    let mut arm = FakeArm::new(&config).unwrap();
    let mut control = ControlLoop::new(&config).unwrap();
    let mut gate = Gate::new("arm");
    let mut state = arm.step(None);
    // Plan a grasp off the control path (planning allocates), then run it inside the window.
    let chain = controller::model::panda().unwrap();
    let grasp = controller::motion::pointing_down(nalgebra::Vector3::new(0.5, 0.1, 0.03));
    let request = shm_types::MotionRequest {
        request_id: 1,
        target_in_base: shm_types::Pose {
            translation_m: grasp.translation.vector.into(),
            rotation_xyzw: [
                grasp.rotation.i,
                grasp.rotation.j,
                grasp.rotation.k,
                grasp.rotation.w,
            ],
        },
        gripper_width_m: 0.05,
        speed_fraction: 0.5,
        kind: shm_types::MotionKind::Grasp as u8,
        ..Default::default()
    };
    let motion = controller::planning::plan(&chain, &config, &request, &state.q).unwrap();
    control.start(motion);
    let before = allocations();
    for _ in 0..CYCLES {
        let admitted = gate.admit(&state).expect("valid state");
        let (command, _) = control.process(admitted);
        state = arm.step(Some(&command));
    }
    let mut bad = state;
    bad.dq[0] = f64::NAN;
    assert!(gate.admit(&bad).is_none());
    assert_eq!(allocations() - before, 0);
    assert_eq!(gate.accepted(), CYCLES);
    assert_eq!(
        control.running(),
        Some(1),
        "the grasp was running during the window"
    );
}

#[test]
fn a_control_cycle_over_shared_memory_allocates_only_iceoryx2_loans() {
    let mut config = Config::defaults().unwrap();
    config.ipc.prefix = unique_prefix("alloc");
    let arm_side = Ipc::open("alloc_arm", &config.ipc).unwrap();
    let controller_side = Ipc::open("alloc_controller", &config.ipc).unwrap();
    let state_tx = arm_side.publisher::<ArmState>().unwrap();
    let mut torque_rx = arm_side.subscriber::<TorqueCommand>().unwrap();
    let mut state_rx = controller_side.subscriber::<ArmState>().unwrap();
    let torque_tx = controller_side.publisher::<TorqueCommand>().unwrap();
    let mut arm = FakeArm::new(&config).unwrap();
    let mut control = ControlLoop::new(&config).unwrap();

    let mut cycle = |state: &mut ArmState| {
        state_tx.send(*state).unwrap();
        let received = state_rx.receive().unwrap().expect("state delivered");
        let (command, _) = control.process(&received);
        drop(received);
        torque_tx.send(command).unwrap();
        let command = torque_rx.receive_latest().unwrap();
        *state = arm.step(command.as_deref());
    };
    let mut state = ArmState {
        control_command_success_rate: 1.0,
        ..Default::default()
    };
    // Warm-up: connections between ports are set up lazily on first use.
    for _ in 0..100 {
        cycle(&mut state);
    }
    let before = allocations();
    for _ in 0..CYCLES {
        cycle(&mut state);
    }
    let sends = 2 * CYCLES;
    assert_eq!(
        allocations() - before,
        sends,
        "one iceoryx2 loan handle per send, nothing else"
    );
    assert_eq!(state.seq, 100 + CYCLES);
    assert_eq!(state_rx.gate().rejected(), 0);
}

#[test]
fn receiving_and_rejecting_allocate_nothing() {
    let mut config = Config::defaults().unwrap();
    config.ipc.prefix = unique_prefix("alloc_bad");
    let ipc = Ipc::open("alloc_reject", &config.ipc).unwrap();
    let tx = ipc.publisher::<ArmState>().unwrap();
    let mut rx = ipc.subscriber::<ArmState>().unwrap();
    let mut bad = ArmState::default();
    bad.q[2] = f64::NAN;
    for _ in 0..10 {
        tx.send(bad).unwrap();
        assert!(rx.receive().unwrap().is_none());
    }
    let mut receive_allocations = 0;
    for _ in 0..1000 {
        tx.send(bad).unwrap();
        let before = allocations();
        assert!(rx.receive().unwrap().is_none());
        receive_allocations += allocations() - before;
    }
    assert_eq!(receive_allocations, 0);
    assert_eq!(rx.gate().rejected(), 1010);
}
