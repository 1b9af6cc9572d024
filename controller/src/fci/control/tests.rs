//! The callback step's view of a robot outside this controller's control session.

use super::*;
use crate::runtime::Queues;
use crate::state_machine::Command;
use robot_model::PANDA;
use shm_types::ControllerMode;

/// The robot at rest at the ready pose in `mode`, at robot time `ms`, its measured torques
/// only the gravity of the model the step uses.
fn robot_state(ms: u64, mode: RobotMode, fci: &FciConfig) -> franka::RobotState {
    let mut model = ArmDynamics::new(PANDA.chain().unwrap());
    model.set_payload(
        PANDA
            .hand
            .flange_load(fci.load_mass_kg, fci.load_com_in_flange_m),
    );
    let g = model.gravity(&PANDA.ready_q_rad);
    franka::RobotState {
        q: PANDA.ready_q_rad,
        q_d: PANDA.ready_q_rad,
        tau_J: core::array::from_fn(|i| g[i]),
        time: franka::Duration::from_millis(ms),
        robot_mode: mode,
        ..Default::default()
    }
}

#[test]
fn a_recovery_does_not_complete_on_a_robot_recovering_under_another_controller() {
    let config = Config::defaults().unwrap();
    let fci = &config.controller.fci;
    let mut queues = Queues::new();
    let (rt, mut io) = queues.split();
    let machine = ControlStateMachine::new(&config).unwrap();
    let mut step = CallbackStep::new(machine, rt, fci).unwrap();
    let mut ms = 0;
    // One state read outside a control session; what the thread reports is dropped.
    let mut read = |step: &mut CallbackStep, io: &mut crate::runtime::IoEnds, mode| {
        ms += 1;
        step.step(
            Some(&robot_state(ms, mode, fci)),
            HandReading::default(),
            false,
        );
        while io.events.dequeue().is_some() {}
        while io.snapshots.dequeue().is_some() {}
    };
    for _ in 0..5 {
        read(&mut step, &mut io, RobotMode::Idle);
    }
    assert_eq!(step.thread().machine().mode(), ControllerMode::Holding);
    read(&mut step, &mut io, RobotMode::Reflex);
    assert_eq!(step.thread().machine().mode(), ControllerMode::Fault);

    let faults_seen = step.thread().machine().faults_raised();
    let recover = Command::Recover {
        request_id: 1,
        faults_seen,
        asked_ns: monotonic_now_ns(),
    };
    assert!(io.commands.enqueue(recover).is_ok());
    // Desk's recovery under way: its states name no error, and still nothing is recovered on
    // them.
    for _ in 0..50 {
        read(&mut step, &mut io, RobotMode::AutomaticErrorRecovery);
        assert_eq!(step.thread().machine().mode(), ControllerMode::Fault);
    }
    assert!(step.thread().recovery_requested());
    // Idle again: the request is carried out.
    read(&mut step, &mut io, RobotMode::Idle);
    assert_eq!(step.thread().machine().mode(), ControllerMode::Holding);
}

#[test]
fn test_settings_are_refused_for_a_robot_that_may_be_real() {
    let mut config = Config::defaults().unwrap();
    assert!(refuse_test_settings(&config, None).is_ok());
    let why = refuse_test_settings(&config, Some("1500"))
        .unwrap_err()
        .to_string();
    assert!(why.contains("IGRASP_TEST_PAD_COMPUTE_US = 1500"), "{why}");
    config.controller.fci.rate_limiter = false;
    let why = refuse_test_settings(&config, None).unwrap_err().to_string();
    assert!(why.contains("rate_limiter = false"), "{why}");
    for fake in ["127.0.0.1:40000", "localhost", "127.0.0.1"] {
        config.controller.fci.robot_address = fake.into();
        assert!(refuse_test_settings(&config, None).is_ok(), "{fake}");
    }
}
