//! The controller's safety behaviour with real processes: the controller binary against the fake
//! arm binary (or against this test acting as a misbehaving arm), driven over the same services
//! the planner and the operator use. Time limits here bound how long a broken test hangs; every
//! assertion is on behaviour (states, statuses, robot-time counts), never on wall-clock speed.

use controller::motion::{JointLimits, StopProfile};
use igrasp_config::Config;
use igrasp_tests::harness::{
    SHARED_MACHINE_CONTROLLER, STARVED_ATTEMPTS, Spawned, free_ports, one_system_at_a_time,
    retry_when_starved, shared_machine_config, starved, starved_if_lost_time, unique_prefix,
    workspace_bin,
};
use node::ipc::{Ipc, Publisher, Subscriber};
use shm_types::{
    ArmState, ControllerMode, ControllerState, FailureReason, FaultCode, MotionKind, MotionRequest,
    MotionState, MotionStatus, StopRequest, TorqueCommand, error_flags,
};
use std::time::{Duration, Instant};

const WAIT: Duration = Duration::from_secs(30);

/// The controller (and, unless the test is the arm, the fake arm) on a prefix of their own.
struct Rig {
    _arm: Option<Spawned>,
    controller: Spawned,
    ipc: Ipc,
    requests: Publisher<MotionRequest>,
    stops: Publisher<StopRequest>,
    statuses: Subscriber<MotionStatus>,
    states: Subscriber<ControllerState>,
    arm_states: Subscriber<ArmState>,
    seen: Vec<MotionStatus>,
    /// Last, so the processes are gone before the next test starts its own.
    _one: std::sync::MutexGuard<'static, ()>,
}

impl Rig {
    /// The fake arm over iceoryx2 in lockstep: these tests time no silence, and a host that
    /// starves the controller on the real-time clock trips the arm's communication reflex or
    /// the controller's state-gap fault instead. The arm waits at most 250 ms for a command,
    /// within the shared-machine configuration's 500 ms arm-lost time-out.
    fn start(tag: &str) -> Self {
        Self::start_on(tag, Some(&["arm", "--lockstep"]), &[])
    }

    /// The fake arm on the real-time clock, for a test of what a silent controller meets.
    fn start_real_time(tag: &str) -> Self {
        Self::start_on(tag, Some(&["arm"]), &[])
    }

    /// The controller alone: the test is its arm.
    fn start_armless(tag: &str) -> Self {
        Self::start_on(tag, None, &[])
    }

    /// The controller's `fci` backend against `sim fci-robot` on free loopback ports.
    fn start_over_fci(tag: &str) -> Self {
        Self::start_over_fci_configured(tag, &shared_machine_config())
    }

    /// [`Rig::start_over_fci`] with the configuration file `config`.
    fn start_over_fci_configured(tag: &str, config: &std::path::Path) -> Self {
        let [robot, gripper] = free_ports();
        // Lockstep: these tests time no silence, and a host that starves the controller trips
        // the robot's communication reflex or the controller's state-gap fault instead (both
        // seen on this project's VM); the robot's clock still measures the stop.
        let arm = [
            "fci-robot",
            "--robot-port",
            &robot,
            "--gripper-port",
            &gripper,
            "--lockstep",
        ];
        let robot = format!("127.0.0.1:{robot}");
        let gripper = format!("127.0.0.1:{gripper}");
        let controller = ["--backend", "fci", "--robot", &robot, "--gripper", &gripper];
        Self::start_configured(tag, Some(&arm), &controller, config)
    }

    /// The fake arm started with `arm` (if any), and the controller with `controller`.
    fn start_on(tag: &str, arm: Option<&[&str]>, controller: &[&str]) -> Self {
        Self::start_configured(tag, arm, controller, &shared_machine_config())
    }

    /// [`Rig::start_on`] with the configuration file `config`.
    fn start_configured(
        tag: &str,
        arm: Option<&[&str]>,
        controller: &[&str],
        config: &std::path::Path,
    ) -> Self {
        let one = one_system_at_a_time();
        let prefix = unique_prefix(tag);
        let config = config.to_str().unwrap().to_owned();
        let arm = arm.map(|args| {
            let mut args = args.to_vec();
            args.extend(["--config", &config]);
            let mut a = Spawned::start(&workspace_bin("sim"), &args, &prefix);
            a.wait_ready();
            a
        });
        let mut args = vec!["--config", &config];
        args.extend_from_slice(controller);
        let mut controller = Spawned::start(&workspace_bin("controller"), &args, &prefix);
        controller.wait_ready();
        let mut c = Config::defaults().unwrap();
        c.ipc.prefix = prefix;
        let ipc = Ipc::open("safety_test", &c.ipc).unwrap();
        Self {
            _arm: arm,
            controller,
            requests: ipc.publisher().unwrap(),
            stops: ipc.publisher().unwrap(),
            statuses: ipc.subscriber().unwrap(),
            states: ipc.subscriber().unwrap(),
            arm_states: ipc.subscriber().unwrap(),
            ipc,
            seen: Vec::new(),
            _one: one,
        }
    }

    fn log(&mut self) -> String {
        self.controller.log_text()
    }

    /// Polls until `done` holds for the newest controller state, or panics with the log.
    fn until_state(
        &mut self,
        what: &str,
        done: impl Fn(&ControllerState) -> bool,
    ) -> ControllerState {
        let deadline = Instant::now() + WAIT;
        while Instant::now() < deadline {
            while let Some(s) = self.states.receive().unwrap() {
                if done(&s) {
                    return s;
                }
            }
            self.pump();
            std::thread::sleep(Duration::from_millis(2));
        }
        panic!("no controller state {what}:\n{}", self.log());
    }

    fn pump(&mut self) {
        while let Some(s) = self.statuses.receive().unwrap() {
            self.seen.push(s);
        }
    }

    /// The final status of `request_id`.
    fn final_status(&mut self, request_id: u64) -> MotionStatus {
        let deadline = Instant::now() + WAIT;
        while Instant::now() < deadline {
            self.pump();
            if let Some(s) = self
                .seen
                .iter()
                .find(|s| s.request_id == request_id && s.state() != Ok(MotionState::Running))
            {
                return *s;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        panic!("no final status for request {request_id}:\n{}", self.log());
    }

    fn running(&mut self, request_id: u64) {
        let deadline = Instant::now() + WAIT;
        while Instant::now() < deadline {
            self.pump();
            if self.seen.iter().any(|s| s.request_id == request_id) {
                return;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        panic!("request {request_id} never started:\n{}", self.log());
    }

    fn send(&self, request_id: u64, kind: MotionKind, at: [f64; 3]) {
        let request = igrasp_tests::fixtures::motion_at(request_id, kind, at);
        self.requests.send(request).unwrap();
    }

    /// Every arm state published since the last call.
    fn arm_states(&mut self) -> Vec<ArmState> {
        let mut out = Vec::new();
        while let Some(s) = self.arm_states.receive().unwrap() {
            out.push(s);
        }
        out
    }

    /// Arm states for `cycles` cycles of robot time from the newest one.
    fn record(&mut self, cycles: u64) -> Vec<ArmState> {
        let mut out = self.arm_states();
        let deadline = Instant::now() + WAIT;
        while out.is_empty() && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(1));
            out.extend(self.arm_states());
        }
        let start = out.last().map_or(0, |s| s.seq);
        while out.last().is_none_or(|s| s.seq < start + cycles) && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(1));
            out.extend(self.arm_states());
            let _ = self.ipc.wait(Duration::ZERO);
        }
        out
    }
}

fn holding(s: &ControllerState) -> bool {
    s.mode() == Ok(ControllerMode::Holding)
}

#[test]
fn stop_mid_motion_brings_the_arm_to_rest_as_predicted_and_nothing_starts_after() {
    stop_mid_motion(Rig::start("stop"));
}

#[test]
fn over_fci_stop_mid_motion_brings_the_arm_to_rest_as_predicted_and_nothing_starts_after() {
    stop_mid_motion(Rig::start_over_fci("stop_fci"));
}

fn stop_mid_motion(mut rig: Rig) {
    rig.until_state("holding", holding);
    rig.send(1, MotionKind::PointAt, [0.5, 0.3, 0.05]);
    rig.running(1);
    // Half a second into the motion: moving fast.
    let before = rig.record(500);
    let at_stop = *before.last().unwrap();
    assert!(
        at_stop.dq.iter().any(|v| v.abs() > 0.05),
        "moving at the stop: {:?}",
        at_stop.dq
    );
    rig.stops
        .send(StopRequest {
            request_id: 2,
            ..Default::default()
        })
        .unwrap();
    let stop = rig.final_status(2);
    assert_eq!(stop.state(), Ok(MotionState::Done), "{stop:?}");
    let point = rig.final_status(1);
    assert_eq!(point.reason(), Ok(FailureReason::Stopped), "{point:?}");
    let after = rig.record(1500);

    // What the deceleration predicts from the measured state (the profile at the robot's
    // limits), plus the impedance controller's tracking error.
    let limits = JointLimits::from_config(&Config::defaults().unwrap().robot, 1.0);
    let predicted = StopProfile::plan(&at_stop.q, &at_stop.dq, &[0.0; 7], &limits);
    let rest = after.last().unwrap();
    for i in 0..7 {
        let travel = (rest.q[i] - at_stop.q[i]).abs();
        let expected = (predicted.rest()[i] - at_stop.q[i]).abs();
        assert!(
            travel <= expected + 0.02,
            "joint {} travelled {travel} rad, predicted {expected}",
            i + 1
        );
    }
    // At rest within the stop's duration plus settling, in robot time.
    let settled = after
        .iter()
        .find(|s| s.dq.iter().all(|v| v.abs() < 0.01))
        .expect("the arm comes to rest");
    let stop_cycles = settled.seq - at_stop.seq;
    assert!(
        (stop_cycles as f64) < (predicted.duration_s() + 0.5) * 1e3,
        "{stop_cycles} cycles to rest, the profile takes {} s",
        predicted.duration_s()
    );
    // Nothing moves afterwards: the cancelled motion never resumes.
    let tail = &after[after.len() - 500..];
    for s in tail {
        for i in 0..7 {
            assert!((s.q[i] - rest.q[i]).abs() < 1e-3, "moved after the stop");
        }
    }
    rig.pump();
    assert!(
        !rig.seen
            .iter()
            .any(|s| s.request_id == 1 && s.state() == Ok(MotionState::Done)),
        "the stopped motion finished anyway"
    );
    let held = rig.until_state("stopped after the stop", stopped);
    assert_eq!(held.stopped, 1, "{held:?}");
}

fn stopped(s: &ControllerState) -> bool {
    s.mode() == Ok(ControllerMode::Stopped)
}

/// Where in a motion the operator stops it.
#[derive(Debug, Clone, Copy)]
enum Phase {
    /// The arm on its way to point.
    Pointing,
    /// A grasp's descent from the pre-grasp, the fingers open.
    Approach,
    /// A grasp's fingers closing.
    Closing,
    /// A home motion after a pointing (the motion the planner used to send after its farewell
    /// pointing was stopped).
    Home,
}

/// The grasp the phases stop: an empty spot of the fake arm's table (the fingers close on
/// nothing), base frame, m.
const GRASP_AT: [f64; 3] = [0.5, 0.0, 0.035];

impl Rig {
    /// Records arm states until `reached` holds for a state and the one before it; panics with
    /// the log if it never does.
    fn until_arm(&mut self, what: &str, mut reached: impl FnMut(&ArmState, &ArmState) -> bool) {
        let deadline = Instant::now() + WAIT;
        let mut last: Option<ArmState> = None;
        while Instant::now() < deadline {
            for s in self.arm_states() {
                if last.is_some_and(|l| reached(&l, &s)) {
                    return;
                }
                last = Some(s);
            }
            self.pump();
            std::thread::sleep(Duration::from_millis(1));
        }
        panic!("the arm never reached {what}:\n{}", self.log());
    }

    /// Starts the motion of `phase` and returns once the arm is in that phase.
    fn enter_phase(&mut self, phase: Phase) {
        let chain = robot_model::PANDA.chain().unwrap();
        let tcp_z = move |s: &ArmState| chain.forward(&s.q).tcp.translation.vector.z;
        match phase {
            Phase::Pointing => {
                self.send(1, MotionKind::PointAt, [0.5, 0.3, 0.05]);
                self.running(1);
                let mut cycles = 0;
                self.until_arm("half a second of pointing", |_, _| {
                    cycles += 1;
                    cycles > 500
                });
            }
            Phase::Approach | Phase::Closing => {
                self.send(1, MotionKind::Grasp, GRASP_AT);
                self.running(1);
                let z = GRASP_AT[2];
                if matches!(phase, Phase::Approach) {
                    self.until_arm("the approach", |a, b| {
                        b.gripper_width_m > 0.055
                            && tcp_z(b) < tcp_z(a)
                            && tcp_z(b) < z + 0.07
                            && tcp_z(b) > z + 0.03
                    });
                } else {
                    self.until_arm("the fingers closing", |a, b| {
                        b.gripper_width_m < a.gripper_width_m - 1e-6
                            && b.gripper_width_m < 0.045
                            && b.gripper_width_m > 0.02
                    });
                }
            }
            Phase::Home => {
                self.send(1, MotionKind::PointAt, [0.5, 0.3, 0.05]);
                assert_eq!(self.final_status(1).state(), Ok(MotionState::Done));
                self.send(2, MotionKind::GoHome, [0.0; 3]);
                self.running(2);
                self.record(400);
            }
        }
    }
}

#[test]
fn a_stop_in_any_phase_holds_the_arm_whatever_is_sent_until_a_resume() {
    for phase in [
        Phase::Pointing,
        Phase::Approach,
        Phase::Closing,
        Phase::Home,
    ] {
        stop_holds_until_resumed(Rig::start("stop_holds"), phase);
    }
}

#[test]
fn over_fci_a_stop_holds_the_arm_whatever_is_sent_until_a_resume() {
    stop_holds_until_resumed(Rig::start_over_fci("stop_holds_fci"), Phase::Closing);
}

/// Without franka-rs's rate limiter between them, the fake robot judges the controller's own
/// torques: a rate beyond the robot's would raise its torque-rate reflex and fail the motions.
#[test]
fn over_fci_without_the_clients_rate_limiter_a_grasp_a_stop_and_a_resume_raise_no_reflex() {
    let config = igrasp_tests::harness::temp_file(
        "no_rate_limiter.toml",
        &format!("{SHARED_MACHINE_CONTROLLER}[controller.fci]\nrate_limiter = false\n"),
    );
    let mut rig = Rig::start_over_fci_configured("no_limiter", &config);
    rig.until_state("holding", holding);
    let log = rig.log();
    assert!(
        log.contains("franka-rs's torque-rate limiter is off"),
        "{log}"
    );
    stop_holds_until_resumed(rig, Phase::Closing);
}

fn stop_holds_until_resumed(mut rig: Rig, phase: Phase) {
    rig.until_state("holding", holding);
    rig.enter_phase(phase);
    rig.stops
        .send(StopRequest {
            request_id: 100,
            ..Default::default()
        })
        .unwrap();
    // Sent once the stop is in force, while it brakes: refused, never run at rest.
    rig.until_state("the stop in force", |s| s.stopped == 1);
    rig.send(101, MotionKind::PointAt, [0.5, -0.3, 0.05]);
    rig.send(102, MotionKind::GoHome, [0.0; 3]);
    let stop = rig.final_status(100);
    assert_eq!(stop.state(), Ok(MotionState::Done), "{phase:?}: {stop:?}");
    // And sent at rest.
    rig.send(103, MotionKind::Grasp, GRASP_AT);
    rig.send(104, MotionKind::Recover, [0.0; 3]);
    rig.send(105, MotionKind::PointAt, [0.5, 0.3, 0.05]);
    for id in [101, 102, 103, 105] {
        let s = rig.final_status(id);
        assert_eq!(
            (s.state(), s.reason()),
            (Ok(MotionState::Failed), Ok(FailureReason::Stopped)),
            "{phase:?}: request {id}: {s:?}"
        );
    }
    let cut = rig.final_status(if matches!(phase, Phase::Home) { 2 } else { 1 });
    assert_eq!(
        cut.reason(),
        Ok(FailureReason::Stopped),
        "{phase:?}: {cut:?}"
    );
    // The stop is answered once no joint moves faster than 0.01 rad/s; the impedance law then
    // settles the last millimetres onto the held setpoint (2 mrad seen, time constant about
    // 0.15 s). From half a second on, five seconds of robot time within 1 mrad of the rest.
    rig.arm_states();
    let settling = rig.record(500);
    let answered = settling[0];
    let rest = *settling.last().unwrap();
    let after = rig.record(5000);
    assert!(
        after.last().unwrap().seq >= rest.seq + 5000,
        "{phase:?}: states {} to {} after rest at {}",
        after.first().unwrap().seq,
        after.last().unwrap().seq,
        rest.seq
    );
    let farthest = |from: &ArmState, states: &[ArmState]| {
        states
            .iter()
            .flat_map(|s| (0..7).map(move |i| (s.q[i] - from.q[i]).abs()))
            .fold(0.0, f64::max)
    };
    let settled = farthest(&answered, &settling);
    assert!(
        settled < 5e-3,
        "{phase:?}: {settled} rad settling after the stop"
    );
    let moved = farthest(&rest, &after);
    assert!(
        moved < 1e-3,
        "{phase:?}: the arm moved {moved} rad after rest"
    );
    let state = rig.until_state("stopped", stopped);
    assert_eq!(state.stopped, 1);
    // A resume, and a motion runs from where the arm was held.
    rig.send(106, MotionKind::Resume, [0.0; 3]);
    assert_eq!(rig.final_status(106).state(), Ok(MotionState::Done));
    rig.until_state("holding after the resume", holding);
    rig.send(107, MotionKind::GoHome, [0.0; 3]);
    let home = rig.final_status(107);
    assert_eq!(
        home.state(),
        Ok(MotionState::Done),
        "{phase:?}: {home:?}\n{}",
        rig.log()
    );
}

#[test]
fn a_stalled_controller_faults_without_a_lunge_and_runs_again_after_recovery() {
    // On the real-time clock: a host that deschedules the arm through the stall is retried.
    retry_when_starved(STARVED_ATTEMPTS, stalled_controller);
}

fn stalled_controller() {
    let mut rig = Rig::start_real_time("stall");
    rig.until_state("holding", holding);
    rig.send(1, MotionKind::PointAt, [0.5, -0.3, 0.05]);
    rig.running(1);
    let before = rig.record(400);
    rig.controller.signal(libc::SIGSTOP);
    std::thread::sleep(Duration::from_millis(50));
    // The arm's cycles since the last state seen before the stop, read while the controller is
    // still stopped: at least as many as it left unanswered.
    let during = rig.arm_states();
    rig.controller.signal(libc::SIGCONT);
    let stopped_cycles = match (before.last(), during.last()) {
        (Some(b), Some(d)) => d.seq - b.seq,
        _ => 0,
    };
    // A host that descheduled the arm too left it fewer cycles than the reflex needs: the
    // attempt tests nothing.
    if stopped_cycles < 22 {
        starved(format!(
            "the arm ran {stopped_cycles} cycles in the controller's 50 ms stop"
        ));
    }
    let resumed = rig.record(5);
    let after = rig.record(1000);
    // The arm raised its communication reflex and braked; nothing pushed it afterwards.
    let braked: Vec<_> = after.iter().filter(|s| s.error_flags != 0).collect();
    assert!(
        !braked.is_empty(),
        "the arm latched no reflex in {stopped_cycles} cycles of the controller stopped"
    );
    let other = braked
        .iter()
        .find(|s| s.error_flags & error_flags::COMMUNICATION_CONSTRAINTS == 0);
    assert!(
        other.is_none(),
        "a reflex other than the communication reflex: flags {:#x} at cycle {} ({stopped_cycles} \
         cycles stopped)",
        other.map_or(0, |s| s.error_flags),
        other.map_or(0, |s| s.seq)
    );
    let peak_tau = after
        .iter()
        .flat_map(|s| s.tau_commanded)
        .fold(0.0f64, |m, t| m.max(t.abs()));
    assert_eq!(peak_tau, 0.0, "a braked arm applies nothing");
    let chain = robot_model::PANDA.chain().unwrap();
    let tcp = |q: &[f64; 7]| chain.forward(q).tcp.translation.vector;
    let start = tcp(&resumed.last().unwrap().q);
    let travel = after
        .iter()
        .map(|s| (tcp(&s.q) - start).norm())
        .fold(0.0, f64::max);
    assert!(travel < 1e-3, "the TCP moved {travel} m after the resume");
    let fault = rig.until_state("in fault", |s| s.mode() == Ok(ControllerMode::Fault));
    assert!(
        matches!(
            fault.fault(),
            Ok(FaultCode::ArmReflex | FaultCode::StateGap)
        ),
        "{fault:?}"
    );
    assert_eq!(
        rig.final_status(1).reason(),
        Ok(FailureReason::ControllerFault)
    );
    // Refused while in fault, accepted after a recovery.
    rig.send(2, MotionKind::GoHome, [0.0; 3]);
    assert_eq!(
        rig.final_status(2).reason(),
        Ok(FailureReason::ControllerFault)
    );
    rig.send(3, MotionKind::Recover, [0.0; 3]);
    assert_eq!(rig.final_status(3).state(), Ok(MotionState::Done));
    rig.until_state("holding after recovery", holding);
    rig.send(4, MotionKind::GoHome, [0.0; 3]);
    let home = rig.final_status(4);
    if home.state() != Ok(MotionState::Done) {
        let s = rig.until_state("in fault", |s| s.mode() == Ok(ControllerMode::Fault));
        starved_if_lost_time("going home after the recovery", &s);
    }
    assert_eq!(
        home.state(),
        Ok(MotionState::Done),
        "{home:?}\n{}",
        rig.log()
    );
}

/// This test is the arm: it publishes states itself.
struct FakeStates {
    out: Publisher<ArmState>,
    commands: Subscriber<TorqueCommand>,
    state: ArmState,
}

impl FakeStates {
    fn new(rig: &Rig) -> Self {
        Self {
            out: rig.ipc.publisher().unwrap(),
            commands: rig.ipc.subscriber().unwrap(),
            state: ArmState {
                q: Config::defaults().unwrap().robot.home_q_rad,
                control_command_success_rate: 1.0,
                ..Default::default()
            },
        }
    }

    /// Publishes `n` states 1 ms apart (as a state would be, `edit` applied to each), and returns
    /// the commands that came back, every one as sent: not through the gate a consumer reads
    /// through, which would drop a command that is not finite before the test could see it.
    fn run(&mut self, n: u64, edit: impl Fn(&mut ArmState)) -> Vec<TorqueCommand> {
        let mut commands = Vec::new();
        for _ in 0..n {
            self.state.seq += 1;
            self.state.robot_time_ns += 1_000_000;
            let mut s = self.state;
            edit(&mut s);
            s.published_ns = shm_types::monotonic_now_ns();
            self.out.send(s).unwrap();
            std::thread::sleep(Duration::from_millis(1));
            while let Some((c, _verdict)) = self.commands.receive_judged().unwrap() {
                commands.push(c);
            }
        }
        commands
    }
}

#[test]
fn a_state_with_a_huge_velocity_and_a_state_gap_are_faults_and_no_command_is_ever_nan() {
    let mut rig = Rig::start_armless("inject");
    let mut arm = FakeStates::new(&rig);
    let mut commands = arm.run(100, |_| {});
    rig.until_state("holding", holding);
    // One state whose velocity would overflow the dynamics.
    commands.extend(arm.run(1, |s| s.dq[2] = 1e300));
    commands.extend(arm.run(50, |_| {}));
    let fault = rig.until_state("in fault", |s| s.mode() == Ok(ControllerMode::Fault));
    assert_eq!(fault.fault(), Ok(FaultCode::InvalidState), "{fault:?}");
    assert!(
        fault.detail.as_str().contains("arm.dq"),
        "{}",
        fault.detail.as_str()
    );
    // Recovery completes at the next healthy state.
    rig.send(1, MotionKind::Recover, [0.0; 3]);
    commands.extend(arm.run(50, |_| {}));
    assert_eq!(rig.final_status(1).state(), Ok(MotionState::Done));
    rig.until_state("holding after recovery", holding);
    // A jump of 50 states: more than the robot tolerates.
    arm.state.seq += 50;
    arm.state.robot_time_ns += 50_000_000;
    commands.extend(arm.run(50, |_| {}));
    let fault = rig.until_state("in fault", |s| s.fault() == Ok(FaultCode::StateGap));
    assert!(fault.fault_value >= 50.0, "{fault:?}");
    assert!(
        commands.len() > 100,
        "the controller answered: {}",
        commands.len()
    );
    assert!(
        commands.iter().all(|c| c.tau.iter().all(|t| t.is_finite())),
        "a command was not finite"
    );
}

#[test]
fn a_grasp_on_an_empty_spot_is_reported_missed() {
    grasp_on_an_empty_spot(Rig::start("empty"));
}

#[test]
fn over_fci_a_grasp_on_an_empty_spot_is_reported_missed() {
    grasp_on_an_empty_spot(Rig::start_over_fci("empty_fci"));
}

fn grasp_on_an_empty_spot(mut rig: Rig) {
    rig.until_state("holding", holding);
    rig.send(1, MotionKind::Grasp, [0.5, 0.0, 0.035]);
    let status = rig.final_status(1);
    assert_eq!(
        status.reason(),
        Ok(FailureReason::GraspMissed),
        "{status:?}\n{}",
        rig.log()
    );
    assert!(
        status.detail.as_str().contains("nothing held"),
        "{}",
        status.detail.as_str()
    );
    // The arm retreated: back home and holding.
    rig.until_state("holding", holding);
}

#[test]
fn a_motion_out_of_the_workspace_or_into_the_table_is_refused_naming_why() {
    let mut rig = Rig::start("refuse");
    rig.until_state("holding", holding);
    rig.send(1, MotionKind::PointAt, [0.5, 0.0, -0.4]);
    let below = rig.final_status(1);
    assert_eq!(below.reason(), Ok(FailureReason::Workspace), "{below:?}");
    assert!(
        below.detail.as_str().contains("workspace"),
        "{}",
        below.detail.as_str()
    );
    // A grasp with the TCP at the table top puts the fingertips into the table.
    rig.send(2, MotionKind::Grasp, [0.5, 0.0, 0.0]);
    let into = rig.final_status(2);
    assert_eq!(into.reason(), Ok(FailureReason::Collision), "{into:?}");
    assert!(
        into.detail.as_str().contains("table"),
        "{}",
        into.detail.as_str()
    );
    // Nothing moved.
    let s = rig.until_state("holding", holding);
    let home = Config::defaults().unwrap().robot.home_q_rad;
    assert!((0..7).all(|i| (s.q_rad[i] - home[i]).abs() < 1e-3));
}

#[test]
fn a_request_during_a_motion_preempts_it_through_a_stop_and_runs() {
    let mut rig = Rig::start("preempt");
    rig.until_state("holding", holding);
    rig.send(1, MotionKind::PointAt, [0.5, -0.3, 0.05]);
    rig.running(1);
    rig.record(400);
    rig.send(2, MotionKind::PointAt, [0.5, 0.3, 0.05]);
    let first = rig.final_status(1);
    assert_eq!(first.reason(), Ok(FailureReason::Preempted), "{first:?}");
    assert!(
        first.detail.as_str().contains("superseded by request 2"),
        "{}",
        first.detail.as_str()
    );
    let second = rig.final_status(2);
    assert_eq!(
        second.state(),
        Ok(MotionState::Done),
        "{second:?}\n{}",
        rig.log()
    );
}

/// The TCP's position at `q`, base frame, m.
fn tcp_at(q: &[f64; 7]) -> nalgebra::Vector3<f64> {
    robot_model::PANDA
        .chain()
        .unwrap()
        .forward(q)
        .tcp
        .translation
        .vector
}

#[test]
fn after_a_collision_the_held_arm_yields_to_a_hand_and_does_not_sag() {
    // Robot time from the arm's first command: 40 N along +y on the TCP for 0.3 s (a collision:
    // joint 1 feels about 12 Nm, beyond the 10 configured here), then 20 N from 2.5 s to 4 s,
    // then nothing.
    let arm = [
        "arm",
        "--lockstep",
        "--push",
        "500:300:0,40,0",
        "--push",
        "2500:1500:0,20,0",
    ];
    let config = igrasp_tests::harness::temp_file(
        "yield.toml",
        &format!(
            "{SHARED_MACHINE_CONTROLLER}external_torque_threshold_nm = [10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0]\n"
        ),
    );
    let mut rig = Rig::start_configured("yield", Some(&arm), &[], &config);
    let first = rig.until_state("holding", holding).arm_seq;
    let fault = rig.until_state("the collision", |s| s.mode() == Ok(ControllerMode::Fault));
    assert_eq!(fault.fault(), Ok(FaultCode::ExternalTorque), "{fault:?}");
    // Every arm state until 8 s of robot time after the first command, and where the arm is
    // held once it has braked (the setpoint stays there under the fault).
    let mut states = rig.arm_states();
    while states.last().is_none_or(|s| s.seq < first + 8000) {
        let more = rig.record(500);
        states.extend(more);
    }
    let held = rig
        .until_state("held", |s| s.arm_seq > first + 8000)
        .q_desired_rad;
    let off = |s: &ArmState| (tcp_at(&s.q) - tcp_at(&held)).norm();
    let during = |from: u64, to: u64| {
        states
            .iter()
            .filter(move |s| (first + from..first + to).contains(&s.seq))
    };
    // Pushed with 20 N, the compliant arm gives way by centimetres (about 7 cm at a tenth of the
    // stiffness; held stiffly, 1 cm).
    let yielded = during(3000, 4000).map(off).fold(0.0, f64::max);
    assert!(
        yielded > 0.04,
        "the held arm gave way {yielded} m to a 20 N push"
    );
    // Unpushed, it does not sag: it stays where it is held, still.
    let quiet: Vec<_> = during(6000, 8000).collect();
    assert!(quiet.len() > 500, "{} states", quiet.len());
    let sag = quiet.iter().map(|s| off(s)).fold(0.0, f64::max);
    assert!(sag < 2e-3, "{sag} m from the held pose without a push");
    let start = tcp_at(&quiet[0].q);
    let drift = quiet
        .iter()
        .map(|s| (tcp_at(&s.q) - start).norm())
        .fold(0.0, f64::max);
    assert!(drift < 1e-3, "drifted {drift} m without a push");
    // A recovery holds it stiffly again where it is.
    rig.send(1, MotionKind::Recover, [0.0; 3]);
    assert_eq!(rig.final_status(1).state(), Ok(MotionState::Done));
}
