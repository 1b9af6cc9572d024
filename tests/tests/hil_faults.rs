//! Faults of the hardware-in-the-loop setup, with real processes: the controller or the fake arm
//! killed with SIGKILL mid-motion, each restarted, and the hand pushed into a table the
//! controller does not know about. One suite, two backends: the fake arm over iceoryx2, and the
//! same world behind the Franka Control Interface (`sim fci-robot`) driven by the controller's
//! `fci` backend, whose world the fake robot publishes over iceoryx2 as the fake arm does.
//! Times are the robot's (arm cycles) or the controller's own measurement of the silence it
//! reacted to, never the test's wall clock.
//!
//! The fake robot behind FCI always runs in lockstep: a host that starves the controller for
//! 20 ms (CI's and this project's VMs do) pauses it instead of tripping the communication reflex
//! before the fault under test, and a killed controller still meets the robot's rule, its reflex
//! 21 lost commands later (waits, not milliseconds). The silences timed over FCI are the
//! controller's own: franka-rs's 1 s read of a robot killed or frozen. Over shared memory the
//! arm stays real-time: a lockstep arm waiting for a starved controller would age its last state
//! past the controller's 30 ms arm-lost time-out. So a shared-memory test whose attempt the host
//! starved is run again, eight attempts at most (`harness::retry_when_starved`). An attempt is
//! starved only by the controller's state: a fault that lost time causes (`harness::lost_time`)
//! before the test caused its own, in place of the table's contact, or once the system was
//! healthy again after recovery; the controller's own `state_gap` or `command_loss` at any
//! time. Any other failure fails at once.
use igrasp_config::Config;
use igrasp_tests::harness::{
    STARVED_ATTEMPTS, Spawned, controller_lost_time, describe, eventually, free_ports, poll_for,
    retry_when_starved, starved, starved_if_lost_time, temp_file, unique_prefix, workspace_bin,
};
use node::ipc::{Ipc, Publisher, Subscriber};
use shm_types::{
    ArmState, ControllerMode, ControllerState, FailureReason, FaultCode, MotionKind, MotionRequest,
    MotionState, MotionStatus, Pose, TorqueCommand, error_flags,
};
use std::path::Path;
use std::time::Duration;

/// The arm-lost time-out these tests run with, ms: below the 50 ms the controller must meet,
/// above what a shared test machine descheduling the arm for a moment needs.
const ARM_LOST_MS: u64 = 30;

/// Which arm the controller drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Backend {
    Shm,
    Fci,
}

/// How long a vanished arm may go unnoticed by the controller's own measure, ms: its time-out
/// over shared memory; over FCI franka-rs's UDP read waits 1 s for a state (fixed in the
/// crate), so the arm is lost after that (the robot itself brakes after 20 ms either way).
fn lost_within_ms(backend: Backend) -> f64 {
    match backend {
        Backend::Shm => 50.0,
        Backend::Fci => 1050.0,
    }
}

struct Bench {
    backend: Backend,
    /// The fake robot's TCP ports (command service, hand), fixed for the bench so a restarted
    /// robot is found where the controller looks.
    ports: (String, String),
    prefix: String,
    config: String,
    arm: Option<Spawned>,
    controller: Option<Spawned>,
    ipc: Ipc,
    requests: Publisher<MotionRequest>,
    statuses: Subscriber<MotionStatus>,
    states: Subscriber<ControllerState>,
    arm_states: Subscriber<ArmState>,
    commands: Subscriber<TorqueCommand>,
    next_id: u64,
    /// Last, so the processes are gone before the next test starts its own.
    _one: std::sync::MutexGuard<'static, ()>,
}

impl Bench {
    fn new(tag: &str, backend: Backend) -> Self {
        let one = igrasp_tests::harness::one_system_at_a_time();
        let prefix = unique_prefix(tag);
        // Deep buffers on the 1 kHz services, so the test's own subscribers miss no state or
        // command while it looks elsewhere. The command-loss check off, as in every
        // shared-machine configuration (`harness::shared_machine_config`): this VM's host drops
        // windows near 0.6 in real-time runs the arm may survive (two `igrasp hil` runs over
        // shared memory with nothing else running: lowest windows 0.47 and 0.62), so most
        // attempts would be starved by it.
        let config = temp_file(
            "hil_faults.toml",
            &format!(
                "[controller]\narm_lost_timeout_ms = {ARM_LOST_MS}\n\
                 min_command_success_rate = 0.0\ncontrol_stall_timeout_ms = 500\n\
                 [ipc.qos.arm_state]\nbuffer = 256\n\
                 [ipc.qos.torque_command]\nbuffer = 256\n"
            ),
        );
        let mut c = Config::load(&config).unwrap();
        c.ipc.prefix = prefix.clone();
        let ipc = Ipc::open("hil_faults_test", &c.ipc).unwrap();
        Self {
            backend,
            ports: free_ports().into(),
            prefix,
            config: config.display().to_string(),
            arm: None,
            controller: None,
            requests: ipc.publisher().unwrap(),
            statuses: ipc.subscriber().unwrap(),
            states: ipc.subscriber().unwrap(),
            arm_states: ipc.subscriber().unwrap(),
            commands: ipc.subscriber().unwrap(),
            ipc,
            next_id: 100,
            _one: one,
        }
    }

    fn start_arm(&mut self, extra: &[&str]) {
        let (robot, gripper) = (&self.ports.0, &self.ports.1);
        let mut args = match self.backend {
            Backend::Shm => vec!["arm"],
            Backend::Fci => vec![
                "fci-robot",
                "--robot-port",
                robot,
                "--gripper-port",
                gripper,
            ],
        };
        args.extend_from_slice(&["--config", &self.config]);
        if self.backend == Backend::Fci {
            args.push("--lockstep");
        }
        args.extend_from_slice(extra);
        let mut a = Spawned::start(&workspace_bin("sim"), &args, &self.prefix);
        a.wait_ready();
        self.arm = Some(a);
    }

    fn start_controller(&mut self) {
        let robot = format!("127.0.0.1:{}", self.ports.0);
        let gripper = format!("127.0.0.1:{}", self.ports.1);
        let mut args = vec!["--config", &self.config];
        if self.backend == Backend::Fci {
            args.extend_from_slice(&["--backend", "fci", "--robot", &robot, "--gripper", &gripper]);
        }
        let mut c = Spawned::start(&workspace_bin("controller"), &args, &self.prefix);
        c.wait_ready();
        self.controller = Some(c);
    }

    fn kill(p: &mut Option<Spawned>) {
        let mut p = p.take().expect("running");
        p.signal(libc::SIGKILL);
        assert_eq!(p.wait_exit(Duration::from_secs(10)).code(), None);
    }

    /// The first controller state that `want` accepts; after 30 s, a panic with the last state
    /// seen and the logs of both processes.
    fn until(&mut self, what: &str, want: impl Fn(&ControllerState) -> bool) -> ControllerState {
        let (states, mut last) = (&mut self.states, None);
        let found = poll_for(&self.ipc, || {
            std::iter::from_fn(|| states.receive().unwrap())
                .inspect(|s| last = Some(*s))
                .find(|s| want(s))
        });
        found.unwrap_or_else(|| self.timed_out(what, last))
    }

    /// No `what` within 30 s: a panic with the last controller state seen (the newest waiting,
    /// else `last`) and the logs of both processes; a starved attempt's when that state is a
    /// fault the controller's lost time caused.
    fn timed_out(&mut self, what: &str, last: Option<ControllerState>) -> ! {
        let last = std::iter::from_fn(|| self.states.receive().unwrap())
            .last()
            .or(last);
        let described = last.map_or("none".into(), |s| describe(&s));
        if last.as_ref().is_some_and(controller_lost_time) {
            starved(format!("no {what}: {described}"));
        }
        panic!(
            "no {what} within 30 s; last controller state: {described}\n{}",
            self.logs()
        )
    }

    /// The logs of both processes so far.
    fn logs(&mut self) -> String {
        let log = |p: &mut Option<Spawned>| p.as_mut().map(Spawned::log_text).unwrap_or_default();
        format!(
            "controller log:\n{}\narm log:\n{}",
            log(&mut self.controller),
            log(&mut self.arm)
        )
    }

    fn send(&mut self, kind: MotionKind, at: [f64; 3]) -> u64 {
        self.next_id += 1;
        self.requests
            .send(MotionRequest {
                request_id: self.next_id,
                target_in_base: Pose {
                    translation_m: at,
                    ..Pose::IDENTITY
                },
                speed_fraction: 0.3,
                kind: kind as u8,
                ..Default::default()
            })
            .unwrap();
        self.next_id
    }

    fn final_status(&mut self, id: u64) -> MotionStatus {
        let statuses = &mut self.statuses;
        let found = poll_for(&self.ipc, || {
            std::iter::from_fn(|| statuses.receive().unwrap())
                .find(|s| s.request_id == id && s.state() != Ok(MotionState::Running))
        });
        found.unwrap_or_else(|| self.timed_out(&format!("final status of request {id}"), None))
    }

    /// Recovers and points: the system works again.
    fn recover_and_point(&mut self) {
        let id = self.send(MotionKind::Recover, [0.0; 3]);
        let s = self.final_status(id);
        assert_eq!(s.state(), Ok(MotionState::Done), "{}", s.detail.as_str());
        self.until("holding after recovery", |s| {
            s.mode() == Ok(ControllerMode::Holding) && s.arm_error_flags == 0
        });
        // Healthy again: from here on, any fault that lost time causes is the host's.
        let id = self.send(MotionKind::PointAt, [0.45, -0.1, 0.05]);
        let s = self.final_status(id);
        if s.state() != Ok(MotionState::Done) {
            let fault = self.until("the fault", |s| s.mode() == Ok(ControllerMode::Fault));
            // Shown if the test fails (libtest keeps a passing test's output to itself).
            eprintln!("{}", self.logs());
            starved_if_lost_time("the point after recovery", &fault);
            panic!("the point after recovery: {}", describe(&fault));
        }
    }

    /// Both processes up, the arm 0.3 s of robot time into a long pointing motion (the
    /// lockstep arm's clock runs faster than the wall's when the host allows).
    fn mid_motion(&mut self) {
        self.start_arm(&[]);
        self.start_controller();
        self.until("holding", holding);
        self.send(MotionKind::PointAt, [0.4, 0.3, 0.05]);
        let start = self.until("moving", moving).arm_seq;
        let now = self.until("0.3 s into the motion", |s| {
            s.arm_seq >= start + 300 || s.mode() != Ok(ControllerMode::Moving)
        });
        // Still moving: a real-time run the host starved has faulted by now, and says so.
        starved_if_lost_time("0.3 s into the motion", &now);
        if now.mode() != Ok(ControllerMode::Moving) {
            let logs = self.logs();
            panic!("0.3 s into the motion: {}\n{logs}", describe(&now));
        }
    }

    /// Whether the arm's log so far has a line containing `text`.
    fn arm_log_has(&mut self, text: &str) -> bool {
        self.arm
            .as_mut()
            .expect("running")
            .log_text()
            .contains(text)
    }

    fn log_has_no_stale_resource(p: &mut Option<Spawned>) {
        let log = p.as_mut().unwrap().log_text();
        assert!(!log.to_lowercase().contains("stale"), "{log}");
    }
}

fn holding(s: &ControllerState) -> bool {
    s.mode() == Ok(ControllerMode::Holding)
}

fn moving(s: &ControllerState) -> bool {
    s.mode() == Ok(ControllerMode::Moving)
}

#[test]
fn a_killed_controller_leaves_the_arm_braked_within_21_ms_and_a_new_one_recovers_it() {
    retry_when_starved(STARVED_ATTEMPTS, || killed_controller(Backend::Shm));
}

#[test]
fn over_fci_a_killed_controller_leaves_the_arm_braked_within_21_ms_and_a_new_one_recovers_it() {
    killed_controller(Backend::Fci);
}

fn killed_controller(backend: Backend) {
    let mut b = Bench::new("kill_ctl", backend);
    b.mid_motion();
    // Watch the arm and the commands from before the kill on, draining every millisecond.
    let (mut states, mut commands) = (Vec::new(), Vec::new());
    commands.extend(std::iter::from_fn(|| b.commands.receive().unwrap()));
    states.extend(std::iter::from_fn(|| b.arm_states.receive().unwrap()));
    b.controller.as_ref().unwrap().signal(libc::SIGKILL);
    // The arm brakes with communication_constraints_violation once more than 20 commands in
    // a row are missing. The last command it applied in time is the one whose torques the
    // state before the reflex still carries (a lost command reuses them): the reflex comes 21
    // cycles of robot time after the state that command answered, and the state showing it
    // one cycle later.
    let (arm_states, sent) = (&mut b.arm_states, &mut b.commands);
    eventually(&b.ipc, "the arm's reflex", || {
        commands.extend(std::iter::from_fn(|| sent.receive().unwrap()));
        states.extend(std::iter::from_fn(|| arm_states.receive().unwrap()));
        states
            .iter()
            .any(|s| s.error_flags & error_flags::COMMUNICATION_CONSTRAINTS != 0)
            .then_some(())
    });
    let after = igrasp_tests::harness::cycles_to_communication_reflex(&states, &commands);
    assert!(
        (21..=22).contains(&after),
        "braked {after} cycles after the last command"
    );
    Bench::kill(&mut b.controller);
    // Held: the next states do not move.
    std::thread::sleep(Duration::from_millis(50));
    let held: Vec<ArmState> = std::iter::from_fn(|| b.arm_states.receive().unwrap()).collect();
    assert!(!held.is_empty());
    for s in &held {
        assert_eq!(s.dq, [0.0; 7], "{s:?}");
        assert_eq!(s.q, held[0].q);
    }
    // A new controller finds the latched reflex, and a recovery brings the system back.
    b.start_controller();
    let s = b.until("the reflex seen", |s| s.mode() == Ok(ControllerMode::Fault));
    assert_eq!(s.fault(), Ok(FaultCode::ArmReflex), "{}", s.detail.as_str());
    b.recover_and_point();
    Bench::log_has_no_stale_resource(&mut b.controller);
}

#[test]
fn a_killed_arm_is_reported_lost_within_50_ms_and_a_new_one_runs_after_recovery() {
    retry_when_starved(STARVED_ATTEMPTS, || killed_arm(Backend::Shm));
}

#[test]
fn over_fci_a_killed_robot_is_reported_lost_within_1_s_and_a_new_one_runs_after_recovery() {
    killed_arm(Backend::Fci);
}

fn killed_arm(backend: Backend) {
    let mut b = Bench::new("kill_arm", backend);
    b.mid_motion();
    Bench::kill(&mut b.arm);
    let lost = b.until("arm lost", |s| s.fault() == Ok(FaultCode::ArmLost));
    // The controller's own measure of the silence it reacted to, ms.
    assert!(
        lost.fault_value <= lost_within_ms(backend),
        "lost after {} ms: {}",
        lost.fault_value,
        lost.detail.as_str()
    );
    // It stops commanding: nothing published after the fault. (Over FCI the commands reach the
    // robot by UDP and only the robot, now dead, republishes them: nothing to watch there.)
    if backend == Backend::Shm {
        std::thread::sleep(Duration::from_millis(100));
        let late: Vec<TorqueCommand> = std::iter::from_fn(|| b.commands.receive().unwrap())
            .filter(|c| c.published_ns > lost.stamp_ns)
            .collect();
        assert!(late.is_empty(), "{} commands after the fault", late.len());
    }
    b.start_arm(&[]);
    b.recover_and_point();
    Bench::log_has_no_stale_resource(&mut b.arm);
}

/// The controller reconnects while the robot is frozen (its reconnect period is 200 ms; the
/// connection waits in the listener's backlog): the thawed robot takes it as a new client and
/// ends the old motion. (A real Panda would have braked 20 ms into the silence; frozen, this
/// one cannot.) An attempt in which the host delayed the controller's reconnect past the thaw
/// tested the other order (the next test's), and is run again.
#[test]
fn over_fci_a_frozen_robot_is_lost_after_the_clients_1_s_and_runs_again_when_it_thaws() {
    retry_when_starved(STARVED_ATTEMPTS, || {
        let mut b = frozen_robot(Duration::from_millis(300));
        if !b.arm_log_has("a new client replaces the old one") {
            starved("the robot thawed before the controller reconnected".into());
        }
    });
}

/// The robot thaws before the controller reconnects (200 ms later): it finds its client gone
/// and the motion orphaned, which its communication reflex ends 21 ms later; the reconnected
/// controller recovers it from that reflex (connected sooner, it would wait for the motion's
/// end first). An attempt in which a starved test thawed the robot only after the reconnect
/// tested the other order, and is run again.
#[test]
fn over_fci_a_robot_that_thaws_before_the_controller_reconnects_is_recovered() {
    retry_when_starved(STARVED_ATTEMPTS, || {
        let mut b = frozen_robot(Duration::ZERO);
        if b.arm_log_has("a new client replaces the old one") {
            starved("the controller reconnected before the robot thawed".into());
        }
        assert!(b.arm_log_has("the client disconnected"));
    });
}

/// SIGSTOP mid-motion; SIGCONT `thawed_after` the controller declared the arm lost; a recovery
/// brings the system back.
fn frozen_robot(thawed_after: Duration) -> Bench {
    let mut b = Bench::new("freeze", Backend::Fci);
    b.mid_motion();
    // SIGSTOP: the connection stays open and nothing answers, as with a pulled cable.
    b.arm.as_ref().unwrap().signal(libc::SIGSTOP);
    let lost = b.until("arm lost", |s| s.fault() == Ok(FaultCode::ArmLost));
    // franka-rs's UDP read waits 1 s for a state; the controller's own measure of the silence.
    assert!(
        (900.0..=lost_within_ms(Backend::Fci)).contains(&lost.fault_value),
        "lost after {} ms: {}",
        lost.fault_value,
        lost.detail.as_str()
    );
    std::thread::sleep(thawed_after);
    b.arm.as_ref().unwrap().signal(libc::SIGCONT);
    b.recover_and_point();
    b
}

#[test]
fn over_fci_the_user_stop_mid_motion_latches_a_fault_that_outlives_its_release() {
    let mut b = Bench::new("user_stop", Backend::Fci);
    b.mid_motion();
    // SIGUSR1 presses the fake robot's user stop.
    b.arm.as_ref().unwrap().signal(libc::SIGUSR1);
    let s = b.until("the fault", |s| s.mode() == Ok(ControllerMode::Fault));
    assert_eq!(s.fault(), Ok(FaultCode::ArmReflex), "{}", s.detail.as_str());
    let stopped = error_flags::USER_STOPPED | error_flags::MOTION_ABORTED;
    assert_ne!(s.arm_error_flags & stopped, 0, "{}", s.detail.as_str());
    // A recovery asked for while the stop is still pressed cannot be carried out: it fails
    // saying why, and is spent: it must not resume the arm by itself once the stop is released.
    let id = b.send(MotionKind::Recover, [0.0; 3]);
    let spent = b.final_status(id);
    assert_eq!(spent.state(), Ok(MotionState::Failed));
    assert_eq!(spent.reason(), Ok(FailureReason::ControllerFault));
    assert!(
        spent.detail.as_str().contains("user stop is pressed"),
        "{}",
        spent.detail.as_str()
    );
    b.arm.as_ref().unwrap().signal(libc::SIGUSR1);
    std::thread::sleep(Duration::from_millis(500));
    let s = b.until("a state after the release", |_| true);
    assert_eq!(s.mode(), Ok(ControllerMode::Fault), "{}", s.detail.as_str());
    // A new recovery after the release brings the system back.
    b.recover_and_point();
}

#[test]
fn over_fci_a_state_with_a_nan_velocity_is_refused_and_the_held_arm_stays_where_it_is() {
    let mut b = Bench::new("nan_state", Backend::Fci);
    // The robot's 4000th state and the four after it (4 s after it started, the controller
    // holding by then) carry a NaN joint velocity on the wire.
    b.start_arm(&["--corrupt-state-at", "4000"]);
    b.start_controller();
    let held = b.until("holding", holding);
    let s = b.until("the fault", |s| s.mode() == Ok(ControllerMode::Fault));
    let detail = s.detail.as_str().to_owned();
    assert_eq!(s.fault(), Ok(FaultCode::InvalidState), "{detail}");
    assert!(detail.contains("arm.dq"), "{detail}");
    assert!(s.rejected_states >= 1, "{s:?}");
    // Refused before it reached the control law: the arm stays where it was held.
    let faulted_ns = s.stamp_ns;
    let s = b.until("0.25 s into the fault", |s| {
        s.stamp_ns > faulted_ns + 250_000_000
    });
    for i in 0..7 {
        let moved = (s.q_rad[i] - held.q_rad[i]).abs();
        assert!(moved < 1e-3, "joint {} moved {moved} rad", i + 1);
    }
    b.recover_and_point();
}

#[test]
fn the_hand_pushed_into_an_unknown_table_trips_the_collision_reflex() {
    retry_when_starved(STARVED_ATTEMPTS, || pushed_into_the_table(Backend::Shm));
}

#[test]
fn over_fci_the_hand_pushed_into_an_unknown_table_trips_the_collision_reflex() {
    pushed_into_the_table(Backend::Fci);
}

fn pushed_into_the_table(backend: Backend) {
    let mut b = Bench::new("table", backend);
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/raised_table.toml");
    b.start_arm(&["--scene", scene.to_str().unwrap()]);
    b.start_controller();
    b.until("holding", holding);
    // The controller believes the table is at z = 0: a point 0.15 m above z = 0.03 is free
    // to it, and 2 cm inside the real table.
    let id = b.send(MotionKind::PointAt, [0.5, 0.0, 0.03]);
    let status = b.final_status(id);
    assert_eq!(status.state(), Ok(MotionState::Failed));
    let s = b.until("the fault", |s| s.mode() == Ok(ControllerMode::Fault));
    starved_if_lost_time("instead of the table", &s);
    let detail = s.detail.as_str().to_owned();
    match s.fault() {
        Ok(FaultCode::ArmReflex) => {
            assert_ne!(s.arm_error_flags & error_flags::COLLISION, 0, "{detail}");
            assert!(detail.contains("collision"), "{detail}");
        }
        // The controller's own external-torque estimate may see the contact first.
        Ok(FaultCode::ExternalTorque) => assert!(detail.contains("external"), "{detail}"),
        other => panic!("{other:?}: {detail}"),
    }
}

#[test]
fn over_fci_a_robot_whose_end_effector_is_not_the_hand_is_refused_by_name() {
    let mut b = Bench::new("end_effector", Backend::Fci);
    b.start_arm(&["--end-effector-kg", "1.6"]);
    let robot = format!("127.0.0.1:{}", b.ports.0);
    let gripper = format!("127.0.0.1:{}", b.ports.1);
    let args = [
        "--config",
        &b.config,
        "--backend",
        "fci",
        "--robot",
        &robot,
        "--gripper",
        &gripper,
    ];
    let mut c = Spawned::start(&workspace_bin("controller"), &args, &b.prefix);
    let code = c.wait_exit(Duration::from_secs(20)).code();
    let log = c.log_text();
    assert_ne!(code, Some(0), "{log}");
    assert!(log.contains("end effector weighs 1.6 kg"), "{log}");
    assert!(log.contains("Franka Hand"), "{log}");
}

/// A grasp over FCI of the first graspable object of `hil_grasps.toml`, against a fake robot
/// started with `robot_flag`: the grasp weighs the object, the robot does not take its load,
/// and the grasp ends `Failed` with the fault latched and the object still in the hand. The
/// controller's log.
fn grasp_whose_load_the_robot_does_not_take(tag: &str, robot_flag: &str) -> String {
    let mut b = Bench::new(tag, Backend::Fci);
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/hil_grasps.toml");
    b.start_arm(&["--scene", file.to_str().unwrap(), robot_flag]);
    b.start_controller();
    b.until("holding", holding);
    let scene = sim::Scene::from_file_or_seed(Some(&file), None).unwrap();
    let table = f64::from(scene.table.top_z_m);
    let grasp = scene
        .objects
        .iter()
        .find_map(|o| sim::truth_grasp::truth_grasp(o, table, 0.01))
        .expect("a graspable object");
    b.next_id += 1;
    let id = b.next_id;
    b.requests
        .send(MotionRequest {
            request_id: id,
            object_id: u64::from(grasp.id),
            target_in_base: grasp.tcp_in_base,
            gripper_width_m: grasp.width_m,
            grasp_force_n: 40.0,
            speed_fraction: 0.5,
            kind: MotionKind::Grasp as u8,
            ..Default::default()
        })
        .unwrap();
    let s = b.final_status(id);
    let detail = s.detail.as_str().to_owned();
    assert_eq!(s.state(), Ok(MotionState::Failed), "{detail}");
    assert!(detail.contains("motion_aborted"), "{detail}");
    let s = b.until("the fault", |s| s.mode() == Ok(ControllerMode::Fault));
    assert_ne!(s.arm_error_flags & error_flags::MOTION_ABORTED, 0, "{s:?}");
    // Weighed and lifted, stopped on the way: the hand still holds the object, the robot the arm.
    assert_eq!(s.grasped, 1, "{s:?}");
    let log = b.controller.as_mut().unwrap().log_text();
    assert!(log.contains("load in the hand identified"), "{log}");
    log
}

#[test]
fn over_fci_a_load_the_robot_refuses_is_a_latched_fault_with_the_object_held() {
    let log = grasp_whose_load_the_robot_does_not_take("refused_load", "--refuse-loads");
    assert!(log.contains("refused its set-up or a load"), "{log}");
}

#[test]
fn over_fci_a_load_the_robot_reports_otherwise_is_a_latched_fault_with_the_object_held() {
    let log = grasp_whose_load_the_robot_does_not_take("misreported_load", "--misreport-loads");
    assert!(
        log.contains("does not report the load it was sent"),
        "{log}"
    );
}
