//! A robot (or hand) whose server hangs while its kernel keeps the connection and its state
//! stream goes on (`sim fci-robot --stop-answering CALL`): every blocking call the controller
//! makes to it has a deadline, past which the controller latches `robot_not_answering` naming
//! the call, drops the connection, and goes on publishing (never a stale `holding`). The arm is
//! never moved afterwards until a recovery. A SIGTERM is obeyed whatever the threads wait on.

use igrasp_tests::harness::{
    Spawned, eventually, free_ports, one_system_at_a_time, shared_machine_config, unique_prefix,
    workspace_bin,
};
use node::ipc::{Ipc, Publisher, Subscriber};
use shm_types::{
    ControllerMode, ControllerState, FaultCode, MotionKind, MotionRequest, MotionState,
    MotionStatus,
};
use std::time::Duration;

/// What the fake robot logs when the controller drops the robot's connection.
const ROBOT_DROPPED: &str = "the client disconnected";

/// The controller over FCI against a fake robot that stops answering at `call`.
struct Rig {
    robot: Spawned,
    controller: Spawned,
    ipc: Ipc,
    requests: Publisher<MotionRequest>,
    statuses: Subscriber<MotionStatus>,
    states: Subscriber<ControllerState>,
    prefix: String,
    _one: std::sync::MutexGuard<'static, ()>,
}

impl Rig {
    fn start(call: &str, robot_extra: &[&str]) -> Self {
        let one = one_system_at_a_time();
        let prefix = unique_prefix("h");
        let config = shared_machine_config();
        let config = config.to_str().unwrap();
        let [robot_port, gripper_port] = free_ports();
        let mut args = vec![
            "fci-robot",
            "--robot-port",
            &robot_port,
            "--gripper-port",
            &gripper_port,
            "--lockstep",
            "--stop-answering",
            call,
            "--config",
            config,
        ];
        args.extend_from_slice(robot_extra);
        let mut robot = Spawned::start(&workspace_bin("sim"), &args, &prefix);
        robot.wait_ready();
        let (robot_at, gripper_at) = (
            format!("127.0.0.1:{robot_port}"),
            format!("127.0.0.1:{gripper_port}"),
        );
        let args = [
            "--config",
            config,
            "--backend",
            "fci",
            "--robot",
            &robot_at,
            "--gripper",
            &gripper_at,
        ];
        let mut controller = Spawned::start(&workspace_bin("controller"), &args, &prefix);
        controller.wait_ready();
        let mut c = igrasp_config::Config::defaults().unwrap();
        c.ipc.prefix = prefix.clone();
        let ipc = Ipc::open("hang_test", &c.ipc).unwrap();
        Self {
            robot,
            controller,
            requests: ipc.publisher().unwrap(),
            statuses: ipc.subscriber().unwrap(),
            states: ipc.subscriber().unwrap(),
            ipc,
            prefix,
            _one: one,
        }
    }

    /// The first controller state `done` accepts.
    fn state(&mut self, what: &str, done: impl Fn(&ControllerState) -> bool) -> ControllerState {
        let states = &mut self.states;
        eventually(&self.ipc, what, || {
            std::iter::from_fn(|| states.receive().unwrap()).find(|s| done(s))
        })
    }

    /// The fault naming `call`, once the controller latched it.
    fn not_answering(&mut self, call: &str) -> ControllerState {
        let needle = format!("robot_not_answering: {call}:");
        let state = self.state(&format!("robot_not_answering: {call}"), |s| {
            s.fault() == Ok(FaultCode::RobotNotAnswering)
        });
        assert_eq!(state.mode(), Ok(ControllerMode::Fault), "{state:?}");
        assert!(
            state.detail.as_str().starts_with(&needle),
            "{}\n{}",
            state.detail.as_str(),
            self.controller.log_text()
        );
        state
    }

    fn send(&self, request_id: u64, kind: MotionKind, at: [f64; 3]) {
        let request = igrasp_tests::fixtures::motion_at(request_id, kind, at);
        self.requests.send(request).unwrap();
    }

    /// The final status of `request_id`.
    fn final_status(&mut self, request_id: u64) -> MotionStatus {
        let statuses = &mut self.statuses;
        eventually(&self.ipc, &format!("request {request_id} ends"), || {
            std::iter::from_fn(|| statuses.receive().unwrap())
                .find(|s| s.request_id == request_id && s.state() != Ok(MotionState::Running))
        })
    }

    /// `igrasp arm status --json`.
    fn arm_status(&self) -> serde_json::Value {
        let out = std::process::Command::new(workspace_bin("igrasp"))
            .args(["arm", "status", "--json", "--config"])
            .arg(shared_machine_config())
            .env(igrasp_config::IPC_PREFIX_ENV, &self.prefix)
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        serde_json::from_str(stdout.lines().last().unwrap_or_default())
            .unwrap_or_else(|e| panic!("{e}: {stdout} {}", String::from_utf8_lossy(&out.stderr)))
    }

    /// The fake robot saw the connection dropped (its log says `dropped`) while the controller
    /// still runs; then SIGTERM: the controller ends (within its 2 s, bounded here generously
    /// for a loaded host), 0, or 1 naming the call it still waited in.
    fn end(mut self, dropped: &str) {
        self.robot.wait_for(dropped, Duration::from_secs(30));
        self.controller.signal(libc::SIGTERM);
        let status = self.controller.wait_exit(Duration::from_secs(20));
        let log = self.controller.log_text();
        match status.code() {
            Some(0) => {}
            Some(1) => assert!(log.contains("waited on the robot in"), "{log}"),
            _ => panic!("{status}: {log}"),
        }
    }
}

#[test]
fn a_robot_that_stops_answering_a_set_up_call_is_a_fault_naming_the_call() {
    for call in [
        "connect",
        "set_collision_behavior",
        "set_joint_impedance",
        "set_load",
    ] {
        let mut rig = Rig::start(call, &[]);
        rig.not_answering(call);
        if call == "connect" {
            // Never connected: the operator sees the fault and the call all the same.
            let status = rig.arm_status();
            assert_eq!(status["fault"], "robot_not_answering", "{status}");
            let detail = status["fault_detail"].as_str().unwrap();
            assert!(
                detail.starts_with("robot_not_answering: connect:"),
                "{status}"
            );
        }
        // The reconnect loop takes over: the controller goes on publishing, and the fault holds.
        let first = rig.state("the fault", |s| {
            s.fault() == Ok(FaultCode::RobotNotAnswering)
        });
        let later = rig.state("a state a second later", |s| {
            s.stamp_ns > first.stamp_ns + 1_000_000_000
        });
        assert_eq!(later.mode(), Ok(ControllerMode::Fault), "{later:?}");
        assert_eq!(later.fault(), Ok(FaultCode::RobotNotAnswering), "{later:?}");
        rig.end(ROBOT_DROPPED);
    }
}

#[test]
fn a_robot_that_stops_answering_at_a_motions_start_is_a_fault_and_nothing_moves_after() {
    {
        let call = "move";
        let mut rig = Rig::start(call, &[]);
        rig.state("holding", |s| s.mode() == Ok(ControllerMode::Holding));
        rig.send(1, MotionKind::PointAt, [0.5, 0.2, 0.05]);
        let fault = rig.not_answering(call);
        let point = rig.final_status(1);
        assert_ne!(point.state(), Ok(MotionState::Done), "{call}: {point:?}");
        // Refused until a recovery.
        rig.send(2, MotionKind::GoHome, [0.0; 3]);
        let home = rig.final_status(2);
        assert_eq!(home.state(), Ok(MotionState::Failed), "{call}: {home:?}");
        assert!(fault.q_rad.iter().all(|q| q.is_finite()));
        rig.end(ROBOT_DROPPED);
    }
}

#[test]
fn a_sigterm_while_the_robot_does_not_answer_the_end_of_torque_control_exits_naming_the_call() {
    // The arm is under torque control while held; at exit the controller ends it, and the
    // robot never answers the end.
    let mut rig = Rig::start("finish_motion", &[]);
    rig.state("holding", |s| s.mode() == Ok(ControllerMode::Holding));
    rig.controller.signal(libc::SIGTERM);
    let status = rig.controller.wait_exit(Duration::from_secs(20));
    let log = rig.controller.log_text();
    assert_eq!(status.code(), Some(1), "{status}: {log}");
    assert!(
        log.contains("still waited on the robot in finish_motion"),
        "{log}"
    );
}

#[test]
fn a_robot_that_stops_answering_its_automatic_error_recovery_is_a_fault_naming_it() {
    // 25 commands lost in a motion trip the robot's communication reflex; the recovery asked
    // for then meets the hung server.
    let mut rig = Rig::start(
        "automatic_error_recovery",
        &["--drop-commands", "25", "--drop-every", "2000"],
    );
    rig.state("holding", |s| s.mode() == Ok(ControllerMode::Holding));
    rig.send(1, MotionKind::PointAt, [0.5, 0.2, 0.05]);
    rig.state("the reflex", |s| s.fault() == Ok(FaultCode::ArmReflex));
    rig.send(2, MotionKind::Recover, [0.0; 3]);
    rig.not_answering("automatic_error_recovery");
    let recover = rig.final_status(2);
    assert_eq!(recover.state(), Ok(MotionState::Failed), "{recover:?}");
    rig.end(ROBOT_DROPPED);
}

#[test]
fn a_hand_that_stops_answering_is_a_fault_naming_the_call() {
    // Connecting, and homing at the first connect: before any motion.
    for call in ["gripper_connect", "homing"] {
        let mut rig = Rig::start(call, &[]);
        rig.not_answering(call);
        rig.end("the hand's client disconnected");
    }
    // A grasp opens the fingers first, then closes them.
    for call in ["gripper_move", "grasp"] {
        let mut rig = Rig::start(call, &[]);
        rig.state("holding", |s| s.mode() == Ok(ControllerMode::Holding));
        rig.send(1, MotionKind::Grasp, [0.5, 0.0, 0.035]);
        rig.not_answering(call);
        let grasp = rig.final_status(1);
        assert_eq!(grasp.state(), Ok(MotionState::Failed), "{call}: {grasp:?}");
        rig.end("the hand's client disconnected");
    }
}
