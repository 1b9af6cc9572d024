//! The fake robot behind the Franka Control Interface (`sim fci-robot`), driven by a real FCI
//! v5 client (franka-rs, what the controller's `fci` backend uses) and by raw bytes: the
//! version check, the reflex a silent client trips after 20 lost cycles (and one that left
//! before its first command), states sent out of order or twice, and requests of the wrong
//! size. Counts are the robot's (cycles, message ids), never the test's wall clock.

use franka::{
    FciVersion, FrankaError, MAX_CUTOFF_FREQUENCY, RealtimeConfig, Robot, RobotMode, RobotOptions,
    Torques, VersionPolicy,
};
use igrasp_tests::harness::{Spawned, free_ports, unique_prefix, workspace_bin};
use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::Duration;

struct FakeRobot {
    process: Spawned,
    address: String,
    _one: std::sync::MutexGuard<'static, ()>,
}

impl FakeRobot {
    fn start(tag: &str, extra: &[&str]) -> Self {
        Self::start_with_prefix(&unique_prefix(tag), extra)
    }

    fn start_with_prefix(prefix: &str, extra: &[&str]) -> Self {
        let one = igrasp_tests::harness::one_system_at_a_time();
        let [robot, gripper] = free_ports();
        let mut args = vec![
            "fci-robot",
            "--robot-port",
            &robot,
            "--gripper-port",
            &gripper,
            "--scene-seed",
            "1",
        ];
        args.extend_from_slice(extra);
        let mut process = Spawned::start(&workspace_bin("sim"), &args, prefix);
        process.wait_ready();
        Self {
            process,
            address: format!("127.0.0.1:{robot}"),
            _one: one,
        }
    }

    /// The controller's own connect (version 5 only, no per-cycle log).
    fn client(&self) -> Robot {
        connect(&self.address)
    }
}

/// Connects as the controller does, to `address`.
fn connect(address: &str) -> Robot {
    let mut fci = igrasp_config::Config::defaults().unwrap().controller.fci;
    fci.robot_address = address.to_owned();
    let robot = controller::fci::connect(&fci).expect("connect");
    // The test thread must not stay at the SCHED_FIFO 99 the connect raised it to.
    controller::realtime_audit::set_ordinary_scheduler().unwrap();
    robot
}

/// A torque-controlled motion of 100 cycles that holds the arm where it is (the torques the
/// robot last applied): the robot takes a motion and ends it as asked.
fn hold_for_100_cycles(client: &Robot) {
    let mut n = 0;
    client
        .control_torques(
            |s, _| {
                n += 1;
                let t = Torques::new(s.tau_J_d);
                if n == 100 {
                    franka::motion_finished(t)
                } else {
                    t
                }
            },
            false,
            MAX_CUTOFF_FREQUENCY,
        )
        .unwrap();
}

/// Sends one robot request `{u32 command, u32 id, u32 size}` + payload; returns the reply's
/// payload.
fn request(stream: &mut TcpStream, command: u32, id: u32, payload: &[u8]) -> Vec<u8> {
    let mut bytes = Vec::new();
    bytes.extend_from_slice(&command.to_le_bytes());
    bytes.extend_from_slice(&id.to_le_bytes());
    bytes.extend_from_slice(&(12 + payload.len() as u32).to_le_bytes());
    bytes.extend_from_slice(payload);
    stream.write_all(&bytes).unwrap();
    let mut header = [0u8; 12];
    stream.read_exact(&mut header).unwrap();
    assert_eq!(u32::from_le_bytes(header[4..8].try_into().unwrap()), id);
    let size = u32::from_le_bytes(header[8..12].try_into().unwrap()) as usize;
    let mut reply = vec![0u8; size - 12];
    stream.read_exact(&mut reply).unwrap();
    reply
}

#[test]
fn a_client_of_another_version_is_refused_with_the_robots_version() {
    let robot = FakeRobot::start("fci_version", &[]);
    // franka-rs asking for v10 (an FR3) hears that this robot speaks 5.
    let options = RobotOptions::new(RealtimeConfig::Ignore)
        .with_version(VersionPolicy::Exact(FciVersion::V10));
    match Robot::with_options(&robot.address, options) {
        Err(FrankaError::IncompatibleVersion { server_version, .. }) => {
            assert_eq!(server_version, 5)
        }
        other => panic!("{:?}", other.map(|_| ())),
    }
    controller::realtime_audit::set_ordinary_scheduler().unwrap();
    // Raw bytes: Connect {version 4, udp port 9} -> {IncompatibleLibraryVersion = 1, 5}.
    let mut s = TcpStream::connect(&robot.address).unwrap();
    let reply = request(&mut s, 0, 0, &[4, 0, 9, 0]);
    assert_eq!(reply, [1, 5, 0]);
    // A Connect of the wrong size is refused: the connection is dropped, by name in the log.
    let mut s = TcpStream::connect(&robot.address).unwrap();
    let mut bad = Vec::new();
    for v in [0u32, 1, 15] {
        bad.extend_from_slice(&v.to_le_bytes());
    }
    bad.extend_from_slice(&[5, 0, 9]);
    s.write_all(&bad).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    let mut rest = [0u8; 1];
    assert_eq!(s.read(&mut rest).unwrap(), 0, "closed without a reply");
    let mut p = robot.process;
    let log = p.wait_for("wrong size", Duration::from_secs(10));
    assert!(log.contains("expected=4"), "{log}");
    // The right version connects, and the robot streams its state.
    let robot = FakeRobot {
        process: p,
        ..robot
    };
    let state = robot.client().read_once().unwrap();
    assert_eq!(state.robot_mode, RobotMode::Idle);
}

#[test]
fn a_client_that_stops_answering_trips_the_communication_reflex_after_20_lost_cycles() {
    // The robot's world over iceoryx2, as the tests of `sim arm` watch it: its states and the
    // torques it received, in deep buffers so none is missed.
    let prefix = unique_prefix("fci_silent");
    let config = igrasp_tests::harness::temp_file(
        "fci_silent.toml",
        "[ipc.qos.arm_state]\nbuffer = 1024\n[ipc.qos.torque_command]\nbuffer = 1024\n",
    );
    let mut c = igrasp_config::Config::load(&config).unwrap();
    c.ipc.prefix = prefix.clone();
    let ipc = node::ipc::Ipc::open("fci_silent_test", &c.ipc).unwrap();
    let mut states = ipc.subscriber::<shm_types::ArmState>().unwrap();
    let mut received = ipc.subscriber::<shm_types::TorqueCommand>().unwrap();
    // Lockstep: the robot counts a command lost only after waiting 250 ms for it, so a host that
    // starves this test's client for a moment pauses the robot instead of tripping the reflex
    // before cycle 200; the silence below is 25 such waits, the rule the same (20 lost).
    let robot = FakeRobot::start_with_prefix(
        &prefix,
        &["--config", config.to_str().unwrap(), "--lockstep"],
    );
    let client = robot.client();
    let mut cycles = 0u32;
    let result = client.control_torques(
        |_state, _| {
            cycles += 1;
            if cycles == 200 {
                // 25 robot cycles without an answer.
                std::thread::sleep(Duration::from_nanos(
                    25 * sim::arm_run::LOCKSTEP_PATIENCE_NS,
                ));
            }
            // A torque of its own each cycle (well within the rate limit), so the robot's
            // record tells which command it applied last.
            let mut tau = [0.0; 7];
            tau[6] = 1e-4 * f64::from(cycles % 100);
            Torques::new(tau)
        },
        false,
        MAX_CUTOFF_FREQUENCY,
    );
    let Err(FrankaError::Control(e)) = result else {
        panic!("{:?}", result)
    };
    assert_eq!(e.move_status, Some(franka::MoveStatus::ReflexAborted));
    assert_eq!(
        e.last_motion_errors.names(),
        ["communication_constraints_violation"]
    );
    assert!(cycles >= 200, "{cycles}");
    // Counted in the robot's cycles: the reflex comes 21 cycles after the state the last applied
    // command answered (the state showing it one cycle later), as on a Panda.
    let states: Vec<_> = std::iter::from_fn(|| states.receive().unwrap()).collect();
    let received: Vec<_> = std::iter::from_fn(|| received.receive().unwrap()).collect();
    let after = igrasp_tests::harness::cycles_to_communication_reflex(&states, &received);
    assert!(
        (21..=22).contains(&after),
        "braked {after} cycles after the last command"
    );
    // The robot stays in its reflex until recovered, and then takes a motion again.
    let state = client.read_once().unwrap();
    assert_eq!(state.robot_mode, RobotMode::Reflex);
    assert!(
        state
            .current_errors
            .get("communication_constraints_violation")
    );
    client.automatic_error_recovery().unwrap();
    // A state sent before the reply may still be queued: the next ones show the recovery.
    let state = (0..5)
        .map(|_| client.read_once().unwrap())
        .find(|s| s.robot_mode == RobotMode::Idle)
        .expect("idle after the recovery");
    assert!(!state.current_errors.any());
    hold_for_100_cycles(&client);
}

/// A client that leaves right after its Move started, before its first command: the robot's
/// communication reflex ends the motion (as a Panda's does), so the next client finds a robot
/// it can recover and move, not a motion that runs for ever.
#[test]
fn a_motion_whose_client_left_before_its_first_command_is_ended_by_the_communication_reflex() {
    let mut robot = FakeRobot::start("fci_orphan", &[]);
    {
        let states = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
        let udp_port = states.local_addr().unwrap().port();
        let mut s = TcpStream::connect(&robot.address).unwrap();
        let mut connect = 5u16.to_le_bytes().to_vec();
        connect.extend_from_slice(&udp_port.to_le_bytes());
        assert_eq!(request(&mut s, 0, 1, &connect), [0, 5, 0]);
        // Move {external controller (2), zero joint velocity generator (1), ...}: started (1).
        let mut r#move = vec![0u8; 56];
        r#move[..4].copy_from_slice(&2u32.to_le_bytes());
        r#move[4..8].copy_from_slice(&1u32.to_le_bytes());
        assert_eq!(request(&mut s, 1, 2, &r#move), [1]);
    }
    // Seen gone before the next client connects (else that one would replace it, ending the
    // motion without a reflex).
    robot
        .process
        .wait_for("the client disconnected", Duration::from_secs(10));
    let client = robot.client();
    // Counted in states, not in time: a motion left running would show Move in every one.
    let reflex = (0..2000)
        .map(|_| client.read_once().unwrap())
        .find(|s| s.robot_mode == RobotMode::Reflex)
        .expect("the orphaned motion ends in a reflex");
    assert!(
        reflex
            .current_errors
            .get("communication_constraints_violation")
    );
    client.automatic_error_recovery().unwrap();
    hold_for_100_cycles(&client);
}

#[test]
fn states_sent_twice_or_out_of_order_reach_the_callback_once_and_in_order_and_the_arm_is_held() {
    let report =
        std::env::temp_dir().join(format!("igrasp_fci_disorder_{}.json", std::process::id()));
    let mut robot = FakeRobot::start(
        "fci_disorder",
        &[
            // Lockstep: the disorder, not the host's scheduling, is what the client meets.
            "--lockstep",
            "--duplicate-every",
            "7",
            "--reorder-every",
            "11",
            "--report",
            report.to_str().unwrap(),
        ],
    );
    let client = robot.client();
    let mut times = Vec::with_capacity(2000);
    client
        .control_torques(
            |s, _| {
                times.push(s.time.as_millis());
                let t = Torques::new(s.tau_J_d);
                if times.len() == 1500 {
                    franka::motion_finished(t)
                } else {
                    t
                }
            },
            false,
            MAX_CUTOFF_FREQUENCY,
        )
        .unwrap();
    assert!(
        times.windows(2).all(|w| w[1] > w[0]),
        "the callback saw a state twice or an older one after a newer"
    );
    // The robot's clock is its message id, cycle + 1. A held-back state (every 11th cycle)
    // arrives after its successor and is dropped, every one of them; a duplicated one (every
    // 7th) reaches the callback once. Other ids may be missing too: a client the machine
    // descheduled answers the newest state, as libfranka does.
    let (first, last) = (times[0], times[times.len() - 1]);
    let held: Vec<u64> = (first..=last).filter(|t| (t - 1) % 11 == 0).collect();
    assert!(held.len() >= 100, "{times:?}");
    let delivered: Vec<u64> = held.iter().copied().filter(|t| times.contains(t)).collect();
    assert!(
        delivered.is_empty(),
        "held-back states reached the callback: {delivered:?}"
    );
    let duplicated = (first..=last).filter(|t| (t - 1) % 7 == 0 && (t - 1) % 11 != 0);
    let duplicated_seen = duplicated.filter(|t| times.contains(t)).count() as u64;

    // The controller's own callback over the same disorder holds the arm without a fault: a
    // dropped state is a counted gap of one, never a StateGap or an invalid state.
    let config = igrasp_config::Config::defaults().unwrap();
    let mut queues = controller::runtime::Queues::new();
    let (rt, mut io) = queues.split();
    let machine = controller::ControlStateMachine::new(&config).unwrap();
    let mut step = controller::fci::CallbackStep::new(machine, rt, &config.controller.fci).unwrap();
    let mut n = 0;
    client
        .control_torques(
            |s, _| {
                n += 1;
                let t = step.torques(s, controller::fci::HandReading::default(), n < 1500);
                while io.events.dequeue().is_some() {}
                while io.snapshots.dequeue().is_some() {}
                t
            },
            true,
            MAX_CUTOFF_FREQUENCY,
        )
        .unwrap();
    let machine = step.thread().machine();
    assert_eq!(machine.fault(), None, "{:?}", machine.fault());
    assert_eq!(machine.faults_raised(), 0);

    // The robot did send the disorder the callbacks saw through: every state seen once above
    // whose id is a 7th was sent twice, every 11th held back.
    drop(client);
    robot.process.signal(libc::SIGTERM);
    let status = robot.process.wait_exit(Duration::from_secs(20));
    assert!(status.success(), "{}", robot.process.log_text());
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let sent_twice = report["fci"]["states_sent_twice"].as_u64().unwrap();
    let held_back = report["fci"]["states_held_back"].as_u64().unwrap();
    assert!(
        sent_twice >= duplicated_seen && duplicated_seen > 100,
        "{report}"
    );
    assert!(held_back >= held.len() as u64, "{report}");
    assert!(step.thread().counters().cycles >= 1500);
}

#[test]
fn a_strict_real_time_controller_refuses_to_start_on_an_ordinary_machine_and_says_what_to_change() {
    // realtime_priority = 0: the control thread is never SCHED_FIFO, so the audit always finds
    // that missing, whatever the kernel.
    let config = igrasp_tests::harness::temp_file(
        "strict.toml",
        "[controller]\nbackend = \"fci\"\n[controller.fci]\nstrict_realtime = true\nrobot_address = \"127.0.0.1:1\"\n",
    );
    let mut c = Spawned::start(
        &workspace_bin("controller"),
        &["--config", config.to_str().unwrap()],
        &unique_prefix("strict"),
    );
    let status = c.wait_exit(Duration::from_secs(20));
    let log = c.log_text();
    assert_ne!(status.code(), Some(0), "{log}");
    assert!(log.contains("strict_realtime"), "{log}");
    assert!(log.contains("realtime_priority"), "{log}");
    assert!(!log.contains("panicked"), "{log}");
}

#[test]
fn a_bad_robot_address_in_the_configuration_is_refused_by_key() {
    let config = igrasp_tests::harness::temp_file(
        "bad_address.toml",
        "[controller.fci]\nrobot_address = \"panda:0\"\n",
    );
    igrasp_tests::harness::fails_on_config(
        &workspace_bin("controller"),
        &[],
        &config,
        &["controller.fci.robot_address", "panda:0"],
    );
}

#[test]
fn a_robot_reflex_below_what_the_controller_allows_a_closing_hand_is_refused() {
    // Joint 2's 40 Nm is below the 50 Nm the controller tolerates while the fingers close.
    let config = igrasp_tests::harness::temp_file(
        "low_reflex.toml",
        "[controller]\nbackend = \"fci\"\n[controller.fci]\nrobot_address = \"127.0.0.1:1\"\n\
         reflex_torque_nm = [60.0, 40.0, 55.0, 55.0, 32.0, 28.0, 24.0]\n",
    );
    let mut c = Spawned::start(
        &workspace_bin("controller"),
        &["--config", config.to_str().unwrap()],
        &unique_prefix("low_reflex"),
    );
    let status = c.wait_exit(Duration::from_secs(20));
    let log = c.log_text();
    assert_ne!(status.code(), Some(0), "{log}");
    assert!(log.contains("reflex_torque_nm[1] = 40 Nm"), "{log}");
    assert!(log.contains("50 Nm while the fingers close"), "{log}");
}
