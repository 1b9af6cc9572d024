//! Every transition of the state machine, driven by hand-made arm states.

use super::*;
use crate::motion::{CartesianLimits, JointLimits, TaskPlanner, pointing_down};
use proptest::prelude::*;
use robot_model::PANDA;
use shm_types::{GripperAction, Rejection, error_flags};

const DT_NS: u64 = PANDA.interface.control_period_ns;

fn config() -> Config {
    Config::defaults().unwrap()
}

/// An arm that follows the desired state exactly and reports the joint torque that motion
/// needs, so neither monitor sees anything unless a test says so.
struct IdealArm {
    state: ArmState,
    model: ArmDynamics,
    /// Mass of an object between the fingers, kg: its weight is felt while they grasp it.
    object_kg: f64,
    holding: bool,
    /// Joint torques of a push on the hand while it holds the object, Nm.
    push_nm: [f64; DOF],
    /// What the arm's model gets wrong, in every measured torque, Nm.
    bias_nm: [f64; DOF],
}

impl IdealArm {
    fn at(q: [f64; DOF]) -> Self {
        Self {
            state: ArmState {
                seq: 1,
                robot_time_ns: DT_NS,
                q,
                control_command_success_rate: 1.0,
                ..Default::default()
            },
            model: ArmDynamics::new(PANDA.chain().unwrap()),
            object_kg: 0.0,
            holding: false,
            push_nm: [0.0; DOF],
            bias_nm: [0.0; DOF],
        }
    }

    /// The next state after one cycle in which the arm did what `m` wanted.
    fn follow(&mut self, m: &ControlStateMachine, command: Option<&TorqueCommand>) -> ArmState {
        let d = m.desired();
        let dt = DT_NS as f64 * 1e-9;
        let ddq: [f64; DOF] = core::array::from_fn(|i| (d.dq[i] - self.state.dq[i]) / dt);
        self.state.tau_measured = self.model.rnea(&self.state.q, &self.state.dq, &ddq, false);
        for (t, b) in self.state.tau_measured.iter_mut().zip(self.bias_nm) {
            *t += b;
        }
        if self.holding {
            let object = robot_model::Payload {
                mass: self.object_kg,
                com_in_tcp: nalgebra::Vector3::zeros(),
            };
            let weight = self.model.payload_gravity(&self.state.q, &object);
            for i in 0..DOF {
                self.state.tau_measured[i] += weight[i] + self.push_nm[i];
            }
        }
        self.state.q = d.q;
        self.state.dq = d.dq;
        if let Some(c) = command {
            self.state.tau_commanded = c.tau;
        }
        self.tick()
    }

    /// The next state with the arm where it is.
    fn tick(&mut self) -> ArmState {
        self.state.seq += 1;
        self.state.robot_time_ns += DT_NS;
        self.state
    }
}

fn planner(chain: &robot_model::ArmChain) -> TaskPlanner<'_> {
    let robot = config().robot;
    TaskPlanner {
        chain,
        joints: JointLimits::from_config(&robot, 0.5),
        cartesian: CartesianLimits::panda(0.5),
        home: robot.home_q_rad,
        dt_s: 1e-3,
        ik: Default::default(),
    }
}

fn move_to(request_id: u64, from: &[f64; DOF], to: &[f64; DOF]) -> Motion {
    let chain = PANDA.chain().unwrap();
    Motion {
        request_id,
        task: planner(&chain).move_to(from, to).unwrap(),
        trail: Default::default(),
    }
}

fn goal_from_ready() -> [f64; DOF] {
    let mut goal = PANDA.ready_q_rad;
    goal[0] += 0.4;
    goal[3] += 0.3;
    goal
}

/// Runs `cycles` cycles with an ideal arm, collecting events.
fn run(m: &mut ControlStateMachine, arm: &mut IdealArm, cycles: usize) -> Vec<Event> {
    let mut all = Vec::new();
    let mut state = arm.state;
    for _ in 0..cycles {
        let (command, events) = m.process(&state);
        all.extend(events);
        while m.take_retired().is_some() {}
        state = arm.follow(m, command.as_ref());
    }
    all
}

fn holding_at_ready() -> (ControlStateMachine, IdealArm) {
    let mut m = ControlStateMachine::new(&config()).unwrap();
    let mut arm = IdealArm::at(PANDA.ready_q_rad);
    let events = run(&mut m, &mut arm, 3);
    assert_eq!(
        events,
        [Event::ModeChanged {
            mode: ControllerMode::Holding
        }]
    );
    (m, arm)
}

fn faults(events: &[Event]) -> Vec<FaultCode> {
    events
        .iter()
        .filter_map(|e| match e {
            Event::Faulted { fault, .. } => Some(fault.code),
            _ => None,
        })
        .collect()
}

#[test]
fn the_first_state_starts_holding_and_every_command_answers_its_state() {
    let mut m = ControlStateMachine::new(&config()).unwrap();
    assert_eq!(m.mode(), ControllerMode::Idle);
    let arm = IdealArm::at(PANDA.ready_q_rad);
    let (command, events) = m.process(&arm.state);
    assert_eq!(m.mode(), ControllerMode::Holding);
    assert_eq!(
        events.as_slice(),
        [Event::ModeChanged {
            mode: ControllerMode::Holding
        }]
    );
    let command = command.expect("holding commands");
    assert_eq!(
        (command.state_seq, command.tau),
        (arm.state.seq, [0.0; DOF])
    );
    // The same state again is not answered twice.
    assert_eq!(m.process(&arm.state).0, None);
}

#[test]
fn a_motion_runs_to_its_goal_and_the_controller_holds_there() {
    let (mut m, mut arm) = holding_at_ready();
    let goal = goal_from_ready();
    let events = m.apply(Command::Start(move_to(9, &PANDA.ready_q_rad, &goal)));
    assert_eq!(
        events.as_slice(),
        [
            Event::Started { request_id: 9 },
            Event::ModeChanged {
                mode: ControllerMode::Moving
            }
        ]
    );
    assert_eq!(m.running(), Some(9));
    let events = run(&mut m, &mut arm, 5000);
    assert_eq!(
        events,
        [
            Event::Finished {
                request_id: 9,
                outcome: Outcome::Done,
                at: goal
            },
            Event::ModeChanged {
                mode: ControllerMode::Holding
            }
        ]
    );
    assert_eq!(m.desired().q, goal);
    assert!(
        m.take_retired().is_none(),
        "run() freed the finished motion"
    );
}

#[test]
fn a_plan_from_elsewhere_and_a_second_plan_while_moving_are_refused() {
    let (mut m, mut arm) = holding_at_ready();
    let mut elsewhere = PANDA.ready_q_rad;
    elsewhere[2] += 0.05;
    let events = m.apply(Command::Start(move_to(1, &elsewhere, &goal_from_ready())));
    assert!(matches!(
        events.as_slice(),
        [Event::Refused {
            request_id: 1,
            why: Refusal::StartMismatch { joint: 3, .. }
        }]
    ));
    assert!(
        m.take_retired().is_some(),
        "the refused plan is handed back to be freed"
    );
    m.apply(Command::Start(move_to(
        2,
        &PANDA.ready_q_rad,
        &goal_from_ready(),
    )));
    run(&mut m, &mut arm, 10);
    let events = m.apply(Command::Start(move_to(
        3,
        &PANDA.ready_q_rad,
        &PANDA.ready_q_rad,
    )));
    assert_eq!(
        events.as_slice(),
        [Event::Refused {
            request_id: 3,
            why: Refusal::Busy
        }]
    );
    assert_eq!(m.running(), Some(2));
}

#[test]
fn stop_decelerates_to_rest_reports_it_and_a_new_plan_starts_from_there() {
    let (mut m, mut arm) = holding_at_ready();
    m.apply(Command::Start(move_to(
        4,
        &PANDA.ready_q_rad,
        &goal_from_ready(),
    )));
    run(&mut m, &mut arm, 400);
    let moving = m.desired();
    assert!(moving.dq.iter().any(|v| v.abs() > 0.05), "mid-motion");
    let events = m.apply(Command::Stop);
    let Some(Event::Stopping { rest: predicted }) = events.first().copied() else {
        panic!("{events:?}")
    };
    assert_eq!(
        &events[1..],
        [
            Event::Preempted { request_id: 4 },
            Event::ModeChanged {
                mode: ControllerMode::Stopping
            }
        ]
    );
    let events = run(&mut m, &mut arm, 2000);
    assert_eq!(m.desired().q, predicted, "it comes to rest where it said");
    let Some((stop_s, at)) = events.iter().find_map(|e| match e {
        Event::Stopped {
            stop_s,
            at,
            settled: true,
        } => Some((*stop_s, *at)),
        _ => None,
    }) else {
        panic!("{events:?}")
    };
    assert_eq!(
        events[0],
        Event::ModeChanged {
            mode: ControllerMode::Stopped
        }
    );
    assert!(stop_s > 0.0 && stop_s < 1.0, "{stop_s}");
    assert_eq!(m.mode(), ControllerMode::Stopped);
    let rest = m.desired().q;
    assert_eq!(at, rest);
    assert!(m.desired().dq.iter().all(|v| *v == 0.0));
    // The stop travelled forward along the motion, not back.
    assert!(rest[0] > moving.q[0]);
    // The stop stays in force: a plan from the rest is refused until a resume.
    let events = m.apply(Command::Start(move_to(5, &rest, &PANDA.ready_q_rad)));
    assert_eq!(
        events.as_slice(),
        [Event::Refused {
            request_id: 5,
            why: Refusal::Stopped
        }]
    );
    assert_eq!(
        m.apply(Command::Resume { request_id: 6 }).as_slice(),
        [
            Event::ModeChanged {
                mode: ControllerMode::Holding
            },
            Event::Resumed {
                request_id: 6,
                at: rest
            }
        ]
    );
    let events = m.apply(Command::Start(move_to(7, &rest, &PANDA.ready_q_rad)));
    assert_eq!(events[0], Event::Started { request_id: 7 });
}

#[test]
fn stop_while_holding_is_done_at_once() {
    let (mut m, _) = holding_at_ready();
    assert_eq!(
        m.apply(Command::Stop).as_slice(),
        [
            Event::ModeChanged {
                mode: ControllerMode::Stopped
            },
            Event::Stopped {
                stop_s: 0.0,
                at: PANDA.ready_q_rad,
                settled: true
            }
        ]
    );
    assert_eq!(m.mode(), ControllerMode::Stopped);
}

#[test]
fn an_arm_reflex_latches_stops_commanding_and_only_recovery_clears_it() {
    let (mut m, mut arm) = holding_at_ready();
    m.apply(Command::Start(move_to(
        6,
        &PANDA.ready_q_rad,
        &goal_from_ready(),
    )));
    run(&mut m, &mut arm, 100);
    arm.state.error_flags = error_flags::COLLISION;
    let state = arm.tick();
    let (command, events) = m.process(&state);
    assert_eq!(command, None, "a braked arm is not commanded");
    assert!(matches!(
        events.as_slice(),
        [
            Event::Faulted { fault, aborted: Some(6), raised: 1 },
            Event::ModeChanged { mode: ControllerMode::Fault }
        ] if fault.code == FaultCode::ArmReflex && fault.arm_flags == error_flags::COLLISION
    ));
    let refused = m.apply(Command::Start(move_to(
        7,
        &PANDA.ready_q_rad,
        &PANDA.ready_q_rad,
    )));
    assert_eq!(
        refused.as_slice(),
        [Event::Refused {
            request_id: 7,
            why: Refusal::InFault(FaultCode::ArmReflex)
        }]
    );
    // Still latched while the arm reports its error, even after a recovery request.
    assert_eq!(
        m.apply(Command::Recover {
            request_id: 8,
            faults_seen: 1,
            asked_ns: 0,
        })
        .as_slice(),
        [Event::RecoverArm { request_id: 8 }]
    );
    assert_eq!(m.process(&arm.tick()).0, None);
    assert_eq!(m.mode(), ControllerMode::Fault);
    // The arm cleared its reflex: hold where it is, filter reset.
    arm.state.error_flags = 0;
    let state = arm.tick();
    let (command, events) = m.process(&state);
    assert_eq!(
        events.as_slice(),
        [
            Event::Recovered {
                request_id: 8,
                at: state.q
            },
            Event::ModeChanged {
                mode: ControllerMode::Holding
            }
        ]
    );
    assert_eq!(m.desired().q, state.q);
    assert!(command.is_some());
}

#[test]
fn too_few_commands_received_is_a_fault_once_the_robot_window_holds_only_ours() {
    let mut m = ControlStateMachine::new(&config()).unwrap();
    let mut arm = IdealArm::at(PANDA.ready_q_rad);
    // What the robot counted before this controller's first 100 commands says nothing of it.
    arm.state.control_command_success_rate = 0.0;
    assert_eq!(faults(&run(&mut m, &mut arm, 100)), []);
    arm.state.control_command_success_rate = 0.6;
    assert_eq!(faults(&run(&mut m, &mut arm, 50)), [], "at the minimum");
    arm.state.control_command_success_rate = 0.59;
    let (command, events) = m.process(&arm.tick());
    assert_eq!(
        command, None,
        "a controller whose commands are lost leaves the arm"
    );
    assert!(matches!(
        events.as_slice(),
        [
            Event::Faulted { fault, aborted: None, .. },
            Event::ModeChanged { mode: ControllerMode::Fault }
        ] if fault.code == FaultCode::CommandLoss && fault.value == 0.59 && fault.limit == 0.6
    ));
    assert!(!m.has_setpoint());
    assert_eq!(m.process(&arm.tick()).0, None);
    // A recovery holds again, and counts its own 100 commands before it judges the link.
    m.apply(Command::Recover {
        request_id: 9,
        faults_seen: 1,
        asked_ns: 0,
    });
    let mut events = Vec::new();
    for _ in 0..100 {
        let (command, more) = m.process(&arm.tick());
        assert!(command.is_some());
        events.extend(more);
    }
    assert_eq!(faults(&events), []);
    assert!(events.contains(&Event::ModeChanged {
        mode: ControllerMode::Holding
    }));
    let (command, events) = m.process(&arm.tick());
    assert_eq!(
        (command, faults(&events)),
        (None, vec![FaultCode::CommandLoss])
    );
}

#[test]
fn a_command_not_sent_restarts_the_count_and_an_older_fault_leaves_the_arm_too() {
    let (mut m, mut arm) = holding_at_ready();
    run(&mut m, &mut arm, 150);
    // Computed outside a control session (over FCI, between motions): the robot reports 0.
    m.command_not_sent();
    arm.state.control_command_success_rate = 0.0;
    for _ in 0..100 {
        assert!(m.process(&arm.tick()).0.is_some());
    }
    assert_eq!(m.fault(), None);
    // A gap latches its own fault and brakes on commands; once they are seen not to arrive,
    // the arm is left to the robot and the first fault stays the one latched.
    arm.state.control_command_success_rate = 1.0;
    arm.state.seq += 30;
    let (command, events) = m.process(&arm.tick());
    assert_eq!(faults(&events), [FaultCode::StateGap]);
    assert!(command.is_some(), "the fault's stop is commanded");
    arm.state.control_command_success_rate = 0.5;
    assert_eq!(m.process(&arm.tick()).0, None);
    assert!(!m.has_setpoint());
    assert_eq!(m.fault().map(|f| f.code), Some(FaultCode::StateGap));
}

#[test]
fn a_minimum_command_success_rate_of_0_checks_nothing() {
    let mut c = config();
    c.controller.min_command_success_rate = 0.0;
    let mut m = ControlStateMachine::new(&c).unwrap();
    let mut arm = IdealArm::at(PANDA.ready_q_rad);
    arm.state.control_command_success_rate = 0.0;
    assert_eq!(faults(&run(&mut m, &mut arm, 300)), []);
    assert_eq!(m.mode(), ControllerMode::Holding);
}

#[test]
fn a_fault_without_a_recovery_request_stays_latched_when_the_arm_is_healthy_again() {
    let (mut m, mut arm) = holding_at_ready();
    arm.state.error_flags = error_flags::TORQUE_RATE_LIMIT;
    m.process(&arm.tick());
    arm.state.error_flags = 0;
    for _ in 0..50 {
        assert_eq!(m.process(&arm.tick()).0, None);
    }
    assert_eq!(m.mode(), ControllerMode::Fault);
}

#[test]
fn a_restarted_arm_and_a_long_gap_are_faults_a_short_gap_is_counted() {
    let (mut m, mut arm) = holding_at_ready();
    // The arm's next state is already one ahead of the last one answered; 5 more are lost.
    arm.state.seq += 5;
    arm.state.robot_time_ns += 5 * DT_NS;
    let (command, events) = m.process(&arm.tick());
    assert!(command.is_some() && events.is_empty());
    assert_eq!(m.snapshot().lost_states, 6);

    arm.state.seq += 21;
    arm.state.robot_time_ns += 21 * DT_NS;
    let (_, events) = m.process(&arm.tick());
    assert_eq!(faults(&events), [FaultCode::StateGap]);

    let (mut m, mut arm) = holding_at_ready();
    arm.state.seq = 0;
    arm.state.robot_time_ns = 0;
    let (command, events) = m.process(&arm.tick());
    assert_eq!(faults(&events), [FaultCode::ArmRestarted]);
    assert_eq!(
        command, None,
        "a restarted arm is not commanded before a recovery"
    );
    m.apply(Command::Recover {
        request_id: 1,
        faults_seen: 1,
        asked_ns: 0,
    });
    let (command, _) = m.process(&arm.tick());
    assert_eq!(m.mode(), ControllerMode::Holding);
    assert!(command.is_some());
}

#[test]
fn silence_beyond_the_time_out_is_arm_lost() {
    let (mut m, _) = holding_at_ready();
    assert!(m.on_silence(9_000_000).is_empty());
    let events = m.on_silence(11_000_000);
    assert_eq!(faults(&events), [FaultCode::ArmLost]);
    assert_eq!(m.fault().unwrap().value, 11.0);
}

#[test]
fn an_invalid_state_is_a_fault() {
    let (mut m, _) = holding_at_ready();
    let why = Rejection::NonFinite {
        field: "arm.dq",
        index: 2,
    };
    let events = m.on_invalid_state(why);
    assert_eq!(faults(&events), [FaultCode::InvalidState]);
    assert_eq!(m.fault().unwrap().rejection, Some(why));
}

#[test]
fn a_state_whose_dynamics_overflow_faults_and_never_yields_a_non_finite_torque() {
    let (mut m, mut arm) = holding_at_ready();
    arm.state.dq = [1e200; DOF];
    let (command, events) = m.process(&arm.tick());
    assert_eq!(command, None);
    assert_eq!(faults(&events), [FaultCode::BadCommand]);
    for _ in 0..20 {
        if let (Some(c), _) = m.process(&arm.tick()) {
            assert!(c.tau.iter().all(|t| t.is_finite()));
        }
    }
    arm.state.dq = [0.0; DOF];
    for _ in 0..5 {
        let (c, _) = m.process(&arm.tick());
        assert!(c.is_none_or(|c| c.tau.iter().all(|t| t.is_finite())));
    }
}

#[test]
fn an_arm_that_does_not_follow_trips_the_following_error() {
    let (mut m, mut arm) = holding_at_ready();
    m.apply(Command::Start(move_to(
        3,
        &PANDA.ready_q_rad,
        &goal_from_ready(),
    )));
    let mut codes = Vec::new();
    for _ in 0..3000 {
        let (_, events) = m.process(&arm.tick());
        codes.extend(faults(&events));
    }
    assert_eq!(codes, [FaultCode::FollowingError]);
    let f = m.fault().unwrap();
    assert!(f.value > f.limit && f.limit == 0.1, "{f}");
}

#[test]
fn a_torque_the_motion_does_not_explain_is_a_collision() {
    let (mut m, mut arm) = holding_at_ready();
    let mut state = arm.state;
    let mut codes = Vec::new();
    for k in 0..200 {
        let (command, events) = m.process(&state);
        codes.extend(faults(&events));
        state = arm.follow(&m, command.as_ref());
        if k > 100 {
            state.tau_measured[1] += 40.0; // pushed on joint 2
        }
    }
    assert_eq!(codes, [FaultCode::ExternalTorque]);
    assert_eq!(m.fault().unwrap().joint, 2);
}

fn grasp_motion(request_id: u64) -> Motion {
    grasp_motion_of(request_id, 0.05)
}

/// A grasp of an object `width_m` wide.
fn grasp_motion_of(request_id: u64, width_m: f64) -> Motion {
    let chain = PANDA.chain().unwrap();
    let grasp = pointing_down(nalgebra::Vector3::new(0.5, 0.1, 0.03));
    Motion {
        request_id,
        task: planner(&chain)
            .grasp(&PANDA.ready_q_rad, &grasp, width_m, 60.0)
            .unwrap(),
        trail: Default::default(),
    }
}

/// Runs a grasp of a 0.05 m object with a gripper that opens at once and closes to `closes_to`
/// (grasped or not).
fn grasp_with(closes_to: f64, grasped: bool) -> Vec<Event> {
    grasp_of_with(0.05, closes_to, grasped)
}

/// [`grasp_with`] for an object `width_m` wide.
fn grasp_of_with(width_m: f64, closes_to: f64, grasped: bool) -> Vec<Event> {
    let (mut m, mut arm) = holding_at_ready();
    let mut all = Vec::new();
    drive_grasp(
        &mut m,
        &mut arm,
        11,
        width_m,
        (closes_to, grasped),
        |_, events| {
            all.extend_from_slice(events);
            events.iter().any(|e| matches!(e, Event::Finished { .. }))
        },
    );
    all
}

/// Runs a grasp (request `request_id`) with a gripper that opens at once and closes to
/// `closes.0` (grasped: `closes.1`), until `done` says so after a cycle.
fn drive_grasp(
    m: &mut ControlStateMachine,
    arm: &mut IdealArm,
    request_id: u64,
    width_m: f64,
    closes: (f64, bool),
    mut done: impl FnMut(&mut ControlStateMachine, &[Event]) -> bool,
) {
    arm.state.gripper_width_m = 0.0;
    m.apply(Command::Start(grasp_motion_of(request_id, width_m)));
    let mut state = arm.state;
    for _ in 0..30_000 {
        let (command, events) = m.process(&state);
        for e in &events {
            if let Event::Gripper {
                action, width_m, ..
            } = e
            {
                (arm.state.gripper_width_m, arm.state.grasped) = match action {
                    GripperAction::Grasp => (closes.0, u8::from(closes.1)),
                    _ => (*width_m, 0),
                };
                arm.holding = arm.state.grasped == 1;
            }
        }
        state = arm.follow(m, command.as_ref());
        if done(m, &events) {
            return;
        }
    }
    panic!("the grasp did not get there in 30 s");
}

#[test]
fn a_grasp_that_holds_the_object_is_done() {
    let events = grasp_with(0.049, true);
    let grippers: Vec<_> = events
        .iter()
        .filter_map(|e| match e {
            Event::Gripper { action, .. } => Some(*action),
            _ => None,
        })
        .collect();
    assert_eq!(grippers, [GripperAction::Move, GripperAction::Grasp]);
    assert!(events.iter().any(|e| matches!(
        e,
        Event::Finished {
            request_id: 11,
            outcome: Outcome::Done,
            ..
        }
    )));
}

#[test]
fn a_grasp_that_closes_on_nothing_retreats_and_is_reported_missed() {
    let events = grasp_with(0.0, false);
    assert!(events.contains(&Event::GraspMissed {
        request_id: 11,
        width_m: 0.0,
        expected_m: 0.05
    }));
    assert!(events.iter().any(|e| matches!(
        e,
        Event::Finished {
            request_id: 11,
            outcome: Outcome::GraspMissed {
                width_m: 0.0,
                expected_m: 0.05,
                grasped: false
            },
            ..
        }
    )));
}

/// When a test pushes on the hand during a grasp.
#[derive(Debug, Clone, Copy)]
enum Push {
    /// While the fingers close, moving at the hand's 0.1 m/s.
    WhileClosing,
    /// 300 cycles from 100 cycles after the fingers stopped on the object.
    OnceStopped,
}

/// Runs a grasp whose fingers close at the hand's speed on the object (0.049 m, grasped) while
/// `push_nm` more than the motion explains is measured on joint `joint` (0-based) when `push`
/// says; returns every event until the motion finishes or faults.
fn grasp_pushed(joint: usize, push_nm: f64, push: Push) -> Vec<Event> {
    let (mut m, mut arm) = holding_at_ready();
    arm.state.gripper_width_m = 0.0;
    m.apply(Command::Start(grasp_motion(13)));
    let mut state = arm.state;
    // Cycles since the fingers began closing, and since they stopped.
    let (mut closing_for, mut stopped_for): (Option<u32>, Option<u32>) = (None, None);
    let step_m = PANDA.hand.finger_speed_m_per_s * 1e-3;
    let mut all = Vec::new();
    for _ in 0..30_000 {
        let (command, events) = m.process(&state);
        for e in &events {
            if let Event::Gripper {
                action, width_m, ..
            } = e
            {
                match action {
                    GripperAction::Grasp => closing_for = Some(0),
                    _ => (arm.state.gripper_width_m, arm.state.grasped) = (*width_m, 0),
                }
            }
        }
        let over = events
            .iter()
            .any(|e| matches!(e, Event::Finished { .. } | Event::Faulted { .. }));
        all.extend_from_slice(&events);
        if over {
            return all;
        }
        if let Some(k) = closing_for.as_mut() {
            *k += 1;
            let w = &mut arm.state.gripper_width_m;
            if *w > 0.049 {
                *w = (*w - step_m).max(0.049);
            } else if stopped_for.is_none() {
                arm.state.grasped = 1;
                stopped_for = Some(0);
            }
        }
        if let Some(k) = stopped_for.as_mut() {
            *k += 1;
        }
        state = arm.follow(&m, command.as_ref());
        let pushing = match push {
            Push::WhileClosing => closing_for.is_some() && stopped_for.is_none(),
            Push::OnceStopped => stopped_for.is_some_and(|k| (100..400).contains(&k)),
        };
        if pushing {
            state.tau_measured[joint] += push_nm;
        }
    }
    panic!("the grasp did not end in 30 s");
}

#[test]
fn while_the_fingers_close_the_shoulder_bears_the_squeeze_but_not_a_collision() {
    // 30 Nm at joint 2: a collision at any other time (20 Nm), the reaction of an off-centre
    // squeeze while the fingers close (2.5 x 20 = 50 Nm).
    let squeezed = grasp_pushed(1, 30.0, Push::WhileClosing);
    assert!(faults(&squeezed).is_empty(), "{:?}", faults(&squeezed));
    assert!(squeezed.iter().any(|e| matches!(
        e,
        Event::Finished {
            outcome: Outcome::Done,
            ..
        }
    )));
    // 60 Nm at joint 2 is beyond even the closing threshold.
    let hit = grasp_pushed(1, 60.0, Push::WhileClosing);
    assert_eq!(faults(&hit), [FaultCode::ExternalTorque]);
    // The wrist keeps its own threshold (14 Nm at joint 6) while the fingers close.
    let wrist = grasp_pushed(5, 20.0, Push::WhileClosing);
    assert_eq!(faults(&wrist), [FaultCode::ExternalTorque]);
}

#[test]
fn once_the_fingers_have_stopped_the_configured_thresholds_hold_again() {
    // The same 30 Nm at joint 2 with the fingers still on the object: a push on the arm.
    let pushed = grasp_pushed(1, 30.0, Push::OnceStopped);
    assert_eq!(faults(&pushed), [FaultCode::ExternalTorque]);
    // Within the configured 20 Nm it is nothing.
    let light = grasp_pushed(1, 15.0, Push::OnceStopped);
    assert!(faults(&light).is_empty(), "{:?}", faults(&light));
}

#[test]
fn after_a_contact_fault_the_braked_arm_is_held_compliant_until_recovered() {
    let (mut m, mut arm) = holding_at_ready();
    m.apply(Command::Start(move_to(
        1,
        &PANDA.ready_q_rad,
        &goal_from_ready(),
    )));
    run(&mut m, &mut arm, 300);
    // A push on the moving arm: a collision.
    arm.holding = true;
    arm.push_nm[0] = 30.0;
    let mut cycles = 0;
    while m.fault().is_none() && cycles < 200 {
        run(&mut m, &mut arm, 1);
        cycles += 1;
    }
    assert_eq!(m.fault().map(|f| f.code), Some(FaultCode::ExternalTorque));
    let braking = m.desired().dq.iter().any(|v| *v != 0.0);
    assert!(braking, "brakes from the motion");
    assert_eq!(m.stiffness_fraction(), 1.0, "braking at full stiffness");
    arm.push_nm[0] = 0.0;
    run(&mut m, &mut arm, 2000);
    assert!(m.desired().dq.iter().all(|v| *v == 0.0), "braked to rest");
    let fraction = config().controller.contact_hold_stiffness_fraction;
    assert_eq!(m.stiffness_fraction(), fraction);
    m.apply(Command::Recover {
        request_id: 2,
        faults_seen: 1,
        asked_ns: 0,
    });
    run(&mut m, &mut arm, 3);
    assert_eq!(m.mode(), ControllerMode::Holding);
    assert_eq!(m.stiffness_fraction(), 1.0, "a recovery restores the gains");
    // Other faults keep the full stiffness.
    let (mut m, mut arm) = holding_at_ready();
    m.on_invalid_state(Rejection::NonFinite {
        field: "arm.q",
        index: 0,
    });
    run(&mut m, &mut arm, 2000);
    assert_eq!(m.stiffness_fraction(), 1.0);
}

#[test]
fn closing_thresholds_are_raised_on_joints_1_to_4_only_and_capped_by_the_torque_limits() {
    let c = config();
    let l = MachineLimits::from_config(&c);
    let base = c.controller.external_torque_threshold_nm;
    for i in 0..DOF {
        let expected = if i < GRASP_CONTACT_JOINTS {
            (GRASP_CONTACT_TORQUE_FACTOR * base[i])
                .min(GRASP_CONTACT_TORQUE_CAP * c.robot.tau_max_nm[i])
        } else {
            base[i]
        };
        assert_eq!(l.closing_torque_nm[i], expected, "joint {}", i + 1);
        if i < GRASP_CONTACT_JOINTS {
            assert!(l.closing_torque_nm[i] < c.robot.tau_max_nm[i]);
        }
    }
    assert_eq!(l.closing_torque_nm[1], 50.0);
}

#[test]
fn fingers_closed_on_nothing_are_no_grasp_of_a_thin_object() {
    // A 12 mm object: the 15 mm tolerance below it would take a closed hand for a grasp.
    let events = grasp_of_with(0.012, 0.0, true);
    assert!(
        events
            .iter()
            .any(|e| matches!(e, Event::GraspMissed { .. })),
        "{events:?}"
    );
    let held = grasp_of_with(0.012, 0.010, true);
    assert!(!held.iter().any(|e| matches!(e, Event::GraspMissed { .. })));
}

#[test]
fn the_approach_waits_for_the_fingers_to_open() {
    let (mut m, mut arm) = holding_at_ready();
    arm.state.gripper_width_m = 0.0;
    m.apply(Command::Start(grasp_motion(12)));
    let mut state = arm.state;
    let mut finished = None;
    // The gripper never opens: the arm waits at the pre-grasp, then gives up.
    for _ in 0..20_000 {
        let (command, events) = m.process(&state);
        finished = finished.or(events.iter().find_map(|e| match e {
            Event::Finished { outcome, .. } => Some(*outcome),
            _ => None,
        }));
        state = arm.follow(&m, command.as_ref());
    }
    assert!(
        matches!(finished, Some(Outcome::GripperNotOpen { needed_m, .. }) if (needed_m - 0.06).abs() < 1e-12)
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    /// Start, preempt (stop) and fault switches keep the desired state jerk-bounded across the
    /// 1 ms step: relative to the previous desired state for starts and stops, relative to the
    /// measured state for a fault (which brakes from where the arm is).
    #[test]
    fn every_switch_is_jerk_bounded(stop_after in 1usize..1500, fault in any::<bool>()) {
        let limits = JointLimits::from_config(&config().robot, 1.0);
        let (mut m, mut arm) = holding_at_ready();
        m.apply(Command::Start(move_to(1, &PANDA.ready_q_rad, &goal_from_ready())));
        let dt = DT_NS as f64 * 1e-9;
        let mut state = arm.state;
        let mut previous = m.desired();
        let mut before_previous = previous;
        for k in 0..3000 {
            if k == stop_after {
                if fault {
                    m.on_invalid_state(Rejection::NonFinite { field: "arm.q", index: 0 });
                    // A fault brakes from the measured state: the ideal arm's measured
                    // acceleration is its last velocity step.
                    previous.ddq = core::array::from_fn(|i| (previous.dq[i] - before_previous.dq[i]) / dt);
                } else {
                    m.apply(Command::Stop);
                }
            }
            let (command, _) = m.process(&state);
            let d = m.desired();
            for i in 0..DOF {
                let jerk = (d.ddq[i] - previous.ddq[i]) / dt;
                prop_assert!(jerk.abs() <= limits.jerk[i] * (1.0 + 1e-6), "step {} joint {} jerk {}", k, i, jerk);
                prop_assert!(d.dq[i].abs() <= limits.dq[i] * (1.0 + 1e-9));
                prop_assert!(d.ddq[i].abs() <= limits.ddq[i] * (1.0 + 1e-9));
                prop_assert!((d.q[i] - previous.q[i]).abs() <= limits.dq[i] * dt * 1.01);
            }
            before_previous = previous;
            previous = d;
            state = arm.follow(&m, command.as_ref());
        }
        prop_assert!(m.desired().dq.iter().all(|v| v.abs() < 1e-9), "at rest in the end");
    }
}

#[test]
fn recovery_waits_for_the_fault_brake_to_finish() {
    let (mut m, mut arm) = holding_at_ready();
    m.apply(Command::Start(move_to(
        1,
        &PANDA.ready_q_rad,
        &goal_from_ready(),
    )));
    run(&mut m, &mut arm, 400);
    m.on_invalid_state(Rejection::NonFinite {
        field: "arm.q",
        index: 0,
    });
    m.apply(Command::Recover {
        request_id: 2,
        faults_seen: 1,
        asked_ns: 0,
    });
    let mut recovered_at = None;
    let mut previous = m.desired();
    let mut state = arm.state;
    for k in 0..2000 {
        let (command, events) = m.process(&state);
        if events.iter().any(|e| matches!(e, Event::Recovered { .. })) {
            recovered_at.get_or_insert(k);
        }
        // No jump at the recovery: the brake ends at rest, and recovery holds there.
        let d = m.desired();
        for i in 0..DOF {
            assert!(
                (d.dq[i] - previous.dq[i]).abs() < 0.05,
                "step {k} joint {i}"
            );
        }
        previous = d;
        state = arm.follow(&m, command.as_ref());
    }
    assert!(recovered_at.is_some_and(|k| k > 5), "{recovered_at:?}");
    assert_eq!(m.mode(), ControllerMode::Holding);
}

#[test]
fn a_stop_under_way_is_answered_when_the_arm_brakes_itself() {
    let (mut m, mut arm) = holding_at_ready();
    m.apply(Command::Start(move_to(
        1,
        &PANDA.ready_q_rad,
        &goal_from_ready(),
    )));
    run(&mut m, &mut arm, 400);
    m.apply(Command::Stop);
    run(&mut m, &mut arm, 5);
    // The arm braked itself: it reports its error and, braked, no velocity.
    arm.state.error_flags = error_flags::COLLISION;
    arm.state.dq = [0.0; DOF];
    let mut stopped = Vec::new();
    for _ in 0..2 * REST_CYCLES {
        let (command, events) = m.process(&arm.tick());
        assert_eq!(command, None);
        stopped.extend(
            events
                .into_iter()
                .filter(|e| matches!(e, Event::Stopped { .. })),
        );
    }
    assert!(
        matches!(stopped.as_slice(), [Event::Stopped { settled: true, .. }]),
        "{stopped:?}"
    );
}

#[test]
fn a_recovery_asked_before_a_newer_fault_does_not_clear_it() {
    let (mut m, mut arm) = holding_at_ready();
    m.on_invalid_state(Rejection::NonFinite {
        field: "arm.q",
        index: 0,
    });
    assert_eq!(m.faults_raised(), 1);
    m.apply(Command::Recover {
        request_id: 1,
        faults_seen: 1,
        asked_ns: 0,
    });
    run(&mut m, &mut arm, 1000);
    assert_eq!(m.mode(), ControllerMode::Holding);
    m.on_invalid_state(Rejection::NonFinite {
        field: "arm.q",
        index: 1,
    });
    // A second request made when only the first fault was known.
    let events = m.apply(Command::Recover {
        request_id: 2,
        faults_seen: 1,
        asked_ns: 0,
    });
    assert_eq!(
        events.as_slice(),
        [Event::Refused {
            request_id: 2,
            why: Refusal::StaleRecovery
        }]
    );
    run(&mut m, &mut arm, 100);
    assert_eq!(m.mode(), ControllerMode::Fault);
}

#[test]
fn a_recovery_the_arm_cannot_carry_out_is_refused_and_the_fault_stays_latched() {
    let (mut m, mut arm) = holding_at_ready();
    arm.state.error_flags = error_flags::USER_STOPPED;
    m.process(&arm.tick());
    m.apply(Command::Recover {
        request_id: 4,
        faults_seen: 1,
        asked_ns: 0,
    });
    let why = "the robot's user stop is pressed: release it";
    assert_eq!(
        m.recovery_impossible(why).as_slice(),
        [Event::Refused {
            request_id: 4,
            why: Refusal::RecoveryImpossible { why }
        }]
    );
    // Spent: the stop released, the fault stays until a new request.
    assert!(m.recovery_impossible(why).is_empty());
    arm.state.error_flags = 0;
    run(&mut m, &mut arm, 100);
    assert_eq!(m.mode(), ControllerMode::Fault);
    m.apply(Command::Recover {
        request_id: 5,
        faults_seen: 1,
        asked_ns: 0,
    });
    run(&mut m, &mut arm, 100);
    assert_eq!(m.mode(), ControllerMode::Holding);
}

#[test]
fn a_restarted_arm_is_never_commanded_from_the_old_session_even_under_a_fault() {
    let (mut m, mut arm) = holding_at_ready();
    m.on_invalid_state(Rejection::NonFinite {
        field: "arm.q",
        index: 0,
    });
    run(&mut m, &mut arm, 500);
    arm.state.seq = 0;
    arm.state.robot_time_ns = 0;
    for _ in 0..20 {
        assert_eq!(m.process(&arm.tick()).0, None);
    }
}

#[test]
fn stopping_while_the_hand_holds_an_object_leaves_the_gripper_alone() {
    let (mut m, mut arm) = holding_at_ready();
    let mut checked = false;
    // Until the grasp was checked (the fingers hold the object) and the arm lifts.
    drive_grasp(&mut m, &mut arm, 21, 0.05, (0.049, true), |m, _| {
        checked |= m.desired().dq.iter().all(|v| *v == 0.0) && m.running().is_some();
        checked && m.desired().dq.iter().any(|v| v.abs() > 0.01) && arm_holds(m)
    });
    let stop = m.apply(Command::Stop);
    assert!(
        !stop.iter().any(|e| matches!(e, Event::Gripper { .. })),
        "{stop:?}"
    );
    assert!(stop.contains(&Event::Preempted { request_id: 21 }));
}

/// The last state the machine saw reports an object in the hand.
fn arm_holds(m: &ControlStateMachine) -> bool {
    m.snapshot().grasped
}

#[test]
fn a_motion_planned_from_the_rest_of_a_preemption_starts_there_without_a_pause() {
    let (mut m, mut arm) = holding_at_ready();
    m.apply(Command::Start(move_to(
        1,
        &PANDA.ready_q_rad,
        &goal_from_ready(),
    )));
    run(&mut m, &mut arm, 400);
    let events = m.apply(Command::Preempt);
    let Some(rest) = events.iter().find_map(|e| match e {
        Event::Stopping { rest } => Some(*rest),
        _ => None,
    }) else {
        panic!("{events:?}")
    };
    // The next motion, planned from the predicted rest, is queued while the arm decelerates.
    assert!(
        m.apply(Command::Start(move_to(2, &rest, &PANDA.ready_q_rad)))
            .is_empty()
    );
    assert_eq!(m.mode(), ControllerMode::Stopping);
    let limits = JointLimits::from_config(&config().robot, 1.0);
    let dt = DT_NS as f64 * 1e-9;
    let mut previous = m.desired();
    let mut state = arm.state;
    let mut started_at = None;
    for k in 0..4000 {
        let (command, events) = m.process(&state);
        if events.contains(&Event::Started { request_id: 2 }) {
            started_at.get_or_insert(k);
            assert_eq!(
                m.desired().q,
                rest,
                "it starts exactly where the stop ended"
            );
        }
        let d = m.desired();
        for i in 0..DOF {
            let jerk = (d.ddq[i] - previous.ddq[i]) / dt;
            assert!(
                jerk.abs() <= limits.jerk[i] * (1.0 + 1e-6),
                "step {k} joint {i}"
            );
        }
        previous = d;
        state = arm.follow(&m, command.as_ref());
    }
    assert!(started_at.is_some_and(|k| k < 400), "{started_at:?}");
    assert_eq!(m.desired().q, PANDA.ready_q_rad);
}

#[test]
fn a_stop_drops_a_motion_queued_behind_a_preemption() {
    let (mut m, mut arm) = holding_at_ready();
    m.apply(Command::Start(move_to(
        1,
        &PANDA.ready_q_rad,
        &goal_from_ready(),
    )));
    run(&mut m, &mut arm, 400);
    let rest = match m.apply(Command::Preempt).first() {
        Some(Event::Stopping { rest }) => *rest,
        other => panic!("{other:?}"),
    };
    m.apply(Command::Start(move_to(2, &rest, &PANDA.ready_q_rad)));
    let events = m.apply(Command::Stop);
    assert!(
        events.contains(&Event::Preempted { request_id: 2 }),
        "{events:?}"
    );
    // Planned from that rest, it would start there: the stop refuses it too.
    let refused = m.apply(Command::Start(move_to(3, &rest, &PANDA.ready_q_rad)));
    assert_eq!(
        refused.as_slice(),
        [Event::Refused {
            request_id: 3,
            why: Refusal::Stopped
        }]
    );
    let events = run(&mut m, &mut arm, 2000);
    assert!(!events.iter().any(|e| matches!(e, Event::Started { .. })));
    assert_eq!(m.mode(), ControllerMode::Stopped);
    assert_eq!(m.desired().q, rest, "held where the stop came to rest");
}

#[test]
fn a_stop_cancels_a_pending_recovery_and_holds_across_a_later_one() {
    let (mut m, mut arm) = holding_at_ready();
    m.apply(Command::Start(move_to(
        1,
        &PANDA.ready_q_rad,
        &goal_from_ready(),
    )));
    run(&mut m, &mut arm, 400);
    m.on_invalid_state(Rejection::NonFinite {
        field: "arm.q",
        index: 0,
    });
    let asked = m.apply(Command::Recover {
        request_id: 2,
        faults_seen: 1,
        asked_ns: 0,
    });
    assert_eq!(asked.as_slice(), [Event::RecoverArm { request_id: 2 }]);
    let events = m.apply(Command::Stop);
    assert_eq!(
        events[0],
        Event::Refused {
            request_id: 2,
            why: Refusal::Stopped
        }
    );
    assert!(!m.recovery_pending());
    // The fault brake ends and the arm is healthy: nothing recovers by itself.
    let events = run(&mut m, &mut arm, 2000);
    assert!(
        !events.iter().any(|e| matches!(e, Event::Recovered { .. })),
        "{events:?}"
    );
    assert_eq!(m.mode(), ControllerMode::Fault);
    // A recovery asked after the stop clears the fault; the stop still holds.
    m.apply(Command::Recover {
        request_id: 3,
        faults_seen: 1,
        asked_ns: 0,
    });
    let events = run(&mut m, &mut arm, 3);
    assert!(
        events
            .iter()
            .any(|e| matches!(e, Event::Recovered { request_id: 3, .. }))
    );
    assert_eq!(m.mode(), ControllerMode::Stopped);
    let at = m.desired().q;
    let refused = m.apply(Command::Start(move_to(4, &at, &PANDA.ready_q_rad)));
    assert_eq!(
        refused.as_slice(),
        [Event::Refused {
            request_id: 4,
            why: Refusal::Stopped
        }]
    );
    m.apply(Command::Resume { request_id: 5 });
    assert_eq!(m.mode(), ControllerMode::Holding);
    let events = m.apply(Command::Start(move_to(6, &at, &PANDA.ready_q_rad)));
    assert_eq!(events.as_slice()[0], Event::Started { request_id: 6 });
}

#[test]
fn a_plan_from_elsewhere_than_the_rest_of_a_stop_is_refused_not_queued() {
    let (mut m, mut arm) = holding_at_ready();
    m.apply(Command::Start(move_to(
        1,
        &PANDA.ready_q_rad,
        &goal_from_ready(),
    )));
    run(&mut m, &mut arm, 400);
    m.apply(Command::Preempt);
    let events = m.apply(Command::Start(move_to(
        2,
        &PANDA.ready_q_rad,
        &goal_from_ready(),
    )));
    assert!(
        matches!(
            events.as_slice(),
            [Event::Refused {
                request_id: 2,
                why: Refusal::StartMismatch { .. }
            }]
        ),
        "{events:?}"
    );
    let events = run(&mut m, &mut arm, 2000);
    assert!(!events.contains(&Event::Started { request_id: 2 }));
}

/// Drives a grasp of a `kg` object until `done`, returning every event.
fn grasp_of_mass(
    m: &mut ControlStateMachine,
    arm: &mut IdealArm,
    kg: f64,
    mut done: impl FnMut(&mut ControlStateMachine, &[Event]) -> bool,
) -> Vec<Event> {
    arm.object_kg = kg;
    let mut all = Vec::new();
    drive_grasp(m, arm, 21, 0.05, (0.049, true), |m, events| {
        all.extend_from_slice(events);
        done(m, events)
    });
    all
}

fn largest_abs(v: &[f64; DOF]) -> f64 {
    v.iter().fold(0.0, |a, t| a.max(t.abs()))
}

fn finished(events: &[Event]) -> Option<Outcome> {
    events.iter().find_map(|e| match e {
        Event::Finished { outcome, .. } => Some(*outcome),
        _ => None,
    })
}

#[test]
fn a_lifted_object_is_weighed_and_its_weight_is_no_external_torque_from_then_on() {
    let (mut m, mut arm) = holding_at_ready();
    let (mut before, mut after, mut since) = (0.0_f64, 0.0_f64, None::<u32>);
    let events = grasp_of_mass(&mut m, &mut arm, 1.2, |m, events| {
        if events
            .iter()
            .any(|e| matches!(e, Event::LoadIdentified { .. }))
        {
            since = Some(0);
        }
        let external = largest_abs(&m.external_torque_nm());
        match since.as_mut() {
            None => before = before.max(external),
            // Past the estimate's low-pass.
            Some(n) if *n > 100 => after = after.max(external),
            Some(n) => *n += 1,
        }
        finished(events).is_some()
    });
    let identified: Vec<_> = events
        .iter()
        .filter_map(|e| match e {
            Event::LoadIdentified {
                request_id: 21,
                mass_kg,
                residual_nm,
                held: true,
                ..
            } => Some((*mass_kg, *residual_nm)),
            _ => None,
        })
        .collect();
    assert_eq!(identified.len(), 1, "{events:?}");
    let (mass, residual) = identified[0];
    assert!(
        (mass - 1.2).abs() < 1e-6 && residual < 1e-6,
        "{mass} kg, {residual} Nm"
    );
    assert!((m.load().held().unwrap().mass - mass).abs() < 1e-12);
    assert_eq!(
        m.load().pending(),
        None,
        "an arm not told of loads takes them at once"
    );
    assert!(before > 3.0, "the unidentified weight reads {before} Nm");
    assert!(after < 0.05, "the identified weight still reads {after} Nm");
    assert_eq!(finished(&events), Some(Outcome::Done));
    assert_eq!(faults(&events), []);
}

#[test]
fn an_arm_that_takes_loads_is_told_at_a_rest_point_and_the_plan_waits_for_it() {
    let (mut m, mut arm) = holding_at_ready();
    m.set_arm_takes_loads(true);
    let (mut waited, mut held_at, mut moved) = (0, None, false);
    let events = grasp_of_mass(&mut m, &mut arm, 0.4, |m, events| {
        if let Some(change) = m.load().pending() {
            let d = m.desired();
            moved |= *held_at.get_or_insert(d.q) != d.q || d.dq.iter().any(|v| *v != 0.0);
            waited += 1;
            if waited == 500 {
                assert!((change.load.unwrap().mass - 0.4).abs() < 1e-6);
                m.load_taken(change);
            }
        }
        finished(events).is_some()
    });
    assert_eq!(waited, 500);
    assert!(!moved, "the plan moved before the arm took the load");
    assert_eq!(finished(&events), Some(Outcome::Done));
    assert_eq!(m.load().pending(), None);
}

#[test]
fn a_load_the_arm_never_takes_ends_the_motion_where_it_waits() {
    let (mut m, mut arm) = holding_at_ready();
    m.set_arm_takes_loads(true);
    let events = grasp_of_mass(&mut m, &mut arm, 0.4, |_, events| {
        finished(events).is_some()
    });
    match finished(&events) {
        Some(Outcome::LoadNotTaken { mass_kg }) => assert!((mass_kg - 0.4).abs() < 1e-6),
        other => panic!("{other:?}"),
    }
    assert_eq!(m.mode(), ControllerMode::Holding);
}

#[test]
fn a_hand_that_lets_go_drops_the_load_and_the_arm_is_told_once_at_rest() {
    let (mut m, mut arm) = holding_at_ready();
    m.set_arm_takes_loads(true);
    grasp_of_mass(&mut m, &mut arm, 0.4, |m, events| {
        if let Some(change) = m.load_change_at_rest() {
            m.load_taken(change);
        }
        finished(events).is_some()
    });
    assert!(m.load().held().is_some() && m.load().pending().is_none());
    let from = m.desired().q;
    let mut to = from;
    to[0] += 0.2;
    let mut motion = move_to(22, &from, &to);
    let mut segments = vec![crate::motion::Segment::Gripper {
        q: from,
        command: crate::motion::GripperMove::Open,
        duration_s: 0.0,
    }];
    segments.extend_from_slice(motion.task.segments());
    motion.task = crate::motion::Task::new(segments);
    m.apply(Command::Start(motion));
    assert_eq!(m.running(), Some(22));
    let mut state = arm.state;
    let (mut all, mut moving_while_pending) = (Vec::new(), 0);
    for _ in 0..10_000 {
        let (command, events) = m.process(&state);
        all.extend_from_slice(&events);
        for e in &events {
            if let Event::Gripper { width_m, .. } = e {
                // The fingers open: the hand holds nothing from the next state on.
                (arm.state.gripper_width_m, arm.state.grasped) = (*width_m, 0);
                arm.holding = false;
            }
        }
        if m.load().pending().is_some() && m.load_change_at_rest().is_none() {
            moving_while_pending += 1;
        }
        state = arm.follow(&m, command.as_ref());
        if finished(&events).is_some() {
            break;
        }
    }
    let released: Vec<_> = all
        .iter()
        .filter_map(|e| match e {
            Event::LoadReleased {
                request_id: 22,
                mass_kg,
            } => Some(*mass_kg),
            _ => None,
        })
        .collect();
    assert!(
        released.len() == 1 && (released[0] - 0.4).abs() < 1e-6,
        "{all:?}"
    );
    assert_eq!(m.load().held(), None);
    assert!(
        moving_while_pending > 100,
        "the arm is never told while it moves"
    );
    assert_eq!(finished(&all), Some(Outcome::Done));
    let change = m.load_change_at_rest().expect("told once at rest");
    assert_eq!(change.load, None);
    m.load_taken(change);
    assert_eq!(m.load().pending(), None);
}

#[test]
fn a_weighing_with_the_hand_pushed_ends_the_grasp_where_it_weighed() {
    let (mut m, mut arm) = holding_at_ready();
    arm.push_nm[0] = 4.0;
    // Something presses on the hand about the base's vertical axis while it holds the object.
    let events = grasp_of_mass(&mut m, &mut arm, 0.4, |_, events| {
        finished(events).is_some()
    });
    match finished(&events) {
        Some(Outcome::LoadUnclear { residual_nm, .. }) => {
            assert!(residual_nm > MAX_RESIDUAL_NM, "{residual_nm}")
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(
        m.load().held(),
        None,
        "no load taken from an unclear weighing"
    );
    assert_eq!(faults(&events), []);
}

#[test]
fn the_tare_takes_a_model_bias_out_and_the_law_carries_the_weighed_load() {
    let (mut m, mut arm) = holding_at_ready();
    // The arm's model is off by 1.5 Nm at joint 2 and -1 Nm at joint 4 everywhere.
    arm.bias_nm[1] = 1.5;
    arm.bias_nm[3] = -1.0;
    let mut identified = None;
    grasp_of_mass(&mut m, &mut arm, 0.6, |_, events| {
        for e in events {
            if let Event::LoadIdentified { mass_kg, .. } = e {
                identified = Some(*mass_kg);
            }
        }
        finished(events).is_some()
    });
    let mass = identified.expect("weighed");
    assert!(
        (mass - 0.6).abs() < 1e-6,
        "the bias read as {} kg",
        mass - 0.6
    );
    // Held at rest where the ideal arm sits exactly: the command settles on the load's weight.
    let mut state = arm.state;
    let mut command = None;
    for _ in 0..500 {
        let (c, _) = m.process(&state);
        command = c;
        state = arm.follow(&m, command.as_ref());
    }
    let weight = arm.model.payload_gravity(
        &state.q,
        &robot_model::Payload {
            mass,
            com_in_tcp: nalgebra::Vector3::zeros(),
        },
    );
    let tau = command.expect("holding").tau;
    for i in 0..DOF {
        assert!(
            (tau[i] - weight[i]).abs() < 1e-3,
            "joint {}: {tau:?} against {weight:?}",
            i + 1
        );
    }
}
