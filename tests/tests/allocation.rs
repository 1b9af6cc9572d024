//! The 1 kHz thread allocates and frees nothing of its own after start-up, through a whole
//! grasp with its events, snapshots, a stop and the hand-back of finished plans. Counted per
//! thread with a global allocator (counts, not times), around each control-thread poll only:
//! the non-real-time side's work between polls (dispatching, planning, freeing) is outside.
//!
//! iceoryx2 0.10 heap-allocates one reference-counted handle per loaned sample (its
//! `ChunkMutSharedState`, an `Rc::new` in `SampleMutUninit::new`, on every loan path including
//! `send_copy`), freed on send; receiving allocates nothing. No 0.10 API avoids it. The test over
//! shared memory pins exactly that: one allocation and one free per torque command, nothing else.

use controller::planning::MotionPlanner;
use controller::runtime::{ArmLink, ControlThread, Dispatcher, Output, Queues, ShmArm};
use controller::{Command, ControlStateMachine, Event};
use igrasp_config::Config;
use igrasp_tests::counting_allocator::{CountingAllocator, allocations, frees};
use igrasp_tests::harness::unique_prefix;
use node::ipc::Ipc;
use robot_model::PANDA;
use shm_types::{ArmState, MotionKind, MotionRequest, Pose, Rejection, TorqueCommand};
use sim::{FakeArm, GraspableObject};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

const CYCLES: u64 = 10_000;

/// The fake arm in-process: each poll steps it with the last command.
struct InProcessArm {
    arm: FakeArm,
    command: Option<TorqueCommand>,
}

impl ArmLink for InProcessArm {
    type Error = core::convert::Infallible;
    fn latest(&mut self) -> Result<Option<ArmState>, Self::Error> {
        Ok(Some(self.arm.step(self.command.take().as_ref())))
    }
    fn rejected(&self) -> (u64, Option<Rejection>) {
        (0, None)
    }
    fn skipped(&self) -> u64 {
        0
    }
    fn send(&mut self, command: TorqueCommand) -> Result<(), Self::Error> {
        self.command = Some(command);
        Ok(())
    }
}

fn grasp_request(config: &Config) -> MotionRequest {
    let tcp = robot_model::PANDA
        .chain()
        .unwrap()
        .forward(&config.robot.home_q_rad)
        .tcp;
    let mut target = controller::motion::pointing_down(nalgebra::Vector3::new(0.5, 0.1, 0.035));
    target.rotation = tcp.rotation;
    let [i, j, k, w] = [
        target.rotation.i,
        target.rotation.j,
        target.rotation.k,
        target.rotation.w,
    ];
    MotionRequest {
        request_id: 1,
        target_in_base: Pose {
            translation_m: target.translation.vector.into(),
            rotation_xyzw: [i, j, k, w],
        },
        gripper_width_m: 0.05,
        grasp_force_n: 60.0,
        speed_fraction: 0.5,
        kind: MotionKind::Grasp as u8,
        ..Default::default()
    }
}

type Ends<'q> = controller::runtime::IoEnds<'q>;

/// Runs `cycles` polls of `thread`, doing the other thread's work in between, and returns the
/// allocations and frees made inside the polls and every event seen.
fn drive<'q, L: ArmLink>(
    thread: &mut ControlThread<'q>,
    link: &mut L,
    io: &mut Ends<'q>,
    cycles: u64,
    mut between: impl FnMut(u64, &mut L, &mut Ends<'q>, &[Output]),
) -> (u64, u64, Vec<Event>)
where
    L::Error: core::fmt::Debug,
{
    let mut dispatcher = Dispatcher::new();
    let (mut allocated, mut freed) = (0, 0);
    let mut seen = Vec::new();
    for k in 0..cycles {
        let (a, f) = (allocations(), frees());
        thread
            .poll(link, k * PANDA.interface.control_period_ns)
            .unwrap();
        allocated += allocations() - a;
        freed += frees() - f;
        let mut outputs = Vec::new();
        while let Some(e) = io.events.dequeue() {
            seen.push(e);
            outputs.extend(dispatcher.on_event(&e));
        }
        while let Some(s) = io.snapshots.dequeue() {
            dispatcher.on_snapshot(&s);
        }
        while io.retired.dequeue().is_some() {}
        between(k, link, io, &outputs);
    }
    (allocated, freed, seen)
}

fn point_request(request_id: u64) -> MotionRequest {
    MotionRequest {
        request_id,
        target_in_base: Pose {
            translation_m: [0.55, -0.2, 0.03],
            ..Pose::IDENTITY
        },
        kind: MotionKind::PointAt as u8,
        ..Default::default()
    }
}

#[test]
fn the_control_thread_allocates_and_frees_nothing_through_a_grasp_and_a_stop() {
    let config = Config::defaults().unwrap();
    let home = config.robot.home_q_rad;
    let object = GraspableObject {
        centre_in_base_m: [0.5, 0.1, 0.035],
        size_m: [0.05, 0.05, 0.07],
        yaw_rad: 0.0,
        round: false,
    };
    let mut link = InProcessArm {
        arm: FakeArm::model(&config, vec![object]).unwrap(),
        command: None,
    };
    let mut queues = Queues::new();
    let (rt, mut io) = queues.split();
    let mut thread = ControlThread::new(ControlStateMachine::new(&config).unwrap(), rt);
    let planner = MotionPlanner::new(&config).unwrap();
    let grasp = planner.plan(&grasp_request(&config), &home, &[]).unwrap();
    let point = planner.plan(&point_request(2), &home, &[]).unwrap();

    // Warm-up: the first state, holding.
    drive(&mut thread, &mut link, &mut io, 5, |_, _, _, _| {});
    io.commands.enqueue(Command::Start(grasp)).unwrap();
    let (allocated, freed, seen) = drive(
        &mut thread,
        &mut link,
        &mut io,
        CYCLES,
        |_, link, _, outputs| {
            for o in outputs {
                if let Output::Gripper(g) = o {
                    link.arm.command_gripper(g);
                }
            }
        },
    );
    assert_eq!(
        (allocated, freed),
        (0, 0),
        "the control thread allocated or freed"
    );
    assert!(
        seen.iter().any(|e| matches!(
            e,
            Event::Finished {
                request_id: 1,
                outcome: controller::state_machine::Outcome::Done,
                ..
            }
        )),
        "the grasp ran to the end inside the window: {seen:?}"
    );
    assert!(
        seen.iter()
            .filter(|e| matches!(e, Event::Gripper { .. }))
            .count()
            >= 2
    );

    // A motion stopped half-way: preempted, brought to rest, its plan handed back to be freed.
    io.commands.enqueue(Command::Start(point)).unwrap();
    let (allocated, freed, seen) = drive(&mut thread, &mut link, &mut io, 3000, |k, _, io, _| {
        if k == 300 {
            io.commands.enqueue(Command::Stop).unwrap();
        }
    });
    assert_eq!(
        (allocated, freed),
        (0, 0),
        "the control thread allocated or freed"
    );
    assert!(
        seen.contains(&Event::Preempted { request_id: 2 }),
        "{seen:?}"
    );
    assert!(
        seen.iter()
            .any(|e| matches!(e, Event::Stopped { stop_s, .. } if *stop_s > 0.0))
    );
}

#[test]
fn over_shared_memory_each_cycle_allocates_only_its_iceoryx2_loan() {
    let mut config = Config::defaults().unwrap();
    config.ipc.prefix = unique_prefix("alloc");
    let arm_side = Ipc::open("alloc_arm", &config.ipc).unwrap();
    let controller_side = Ipc::open("alloc_controller", &config.ipc).unwrap();
    let state_tx = arm_side.publisher::<ArmState>().unwrap();
    let mut torque_rx = arm_side.subscriber::<TorqueCommand>().unwrap();
    let mut link = ShmArm::open(&controller_side).unwrap();
    let mut arm = FakeArm::model(&config, vec![]).unwrap();
    let mut queues = Queues::new();
    let (rt, mut io) = queues.split();
    let mut thread = ControlThread::new(ControlStateMachine::new(&config).unwrap(), rt);
    let point = MotionPlanner::new(&config)
        .unwrap()
        .plan(&point_request(3), &config.robot.home_q_rad, &[])
        .unwrap();

    let mut state = arm.state();
    let mut cycle = |thread: &mut ControlThread<'_>, link: &mut ShmArm, k: u64| -> (u64, u64) {
        state.published_ns = shm_types::monotonic_now_ns();
        state_tx.send(state).unwrap();
        let (a, f) = (allocations(), frees());
        thread
            .poll(link, k * PANDA.interface.control_period_ns)
            .unwrap();
        let counts = (allocations() - a, frees() - f);
        let command = torque_rx.receive_latest().unwrap();
        state = arm.step(command.as_ref());
        counts
    };
    // Warm-up: connections between ports are set up lazily on first use.
    for k in 0..100 {
        cycle(&mut thread, &mut link, k);
    }
    io.commands.enqueue(Command::Start(point)).unwrap();
    let (mut allocated, mut freed) = (0, 0);
    for k in 100..100 + CYCLES {
        let (a, f) = cycle(&mut thread, &mut link, k);
        allocated += a;
        freed += f;
        while io.events.dequeue().is_some() {}
        while io.snapshots.dequeue().is_some() {}
        while io.retired.dequeue().is_some() {}
    }
    assert_eq!(
        (allocated, freed),
        (CYCLES, CYCLES),
        "one iceoryx2 loan handle per torque command, nothing else"
    );
    assert_eq!(thread.counters().cycles, 100 + CYCLES);
    assert_eq!(link.rejected().0, 0);
}

#[test]
fn receiving_and_rejecting_allocate_nothing() {
    let mut config = Config::defaults().unwrap();
    config.ipc.prefix = unique_prefix("alloc_bad");
    let ipc = Ipc::open("alloc_reject", &config.ipc).unwrap();
    let tx = ipc.publisher::<ArmState>().unwrap();
    let mut rx = ipc.subscriber::<ArmState>().unwrap().quiet();
    let mut bad = ArmState::default();
    bad.q[2] = f64::NAN;
    for _ in 0..10 {
        tx.send(bad).unwrap();
        assert!(rx.receive().unwrap().is_none());
    }
    let mut receive_allocations = 0;
    for _ in 0..1000 {
        tx.send(bad).unwrap();
        let (a, f) = (allocations(), frees());
        assert!(rx.receive().unwrap().is_none());
        receive_allocations += allocations() - a + frees() - f;
    }
    assert_eq!(receive_allocations, 0);
    assert_eq!(rx.gate().rejected(), 1010);
}

#[test]
fn over_fci_the_callback_and_franka_rs_loop_allocate_nothing_through_a_motion() {
    use franka::MAX_CUTOFF_FREQUENCY;
    let mut config = Config::defaults().unwrap();
    // The robot in lockstep: what is counted is allocations, and on a shared machine a late
    // callback would otherwise lose commands until the communication reflex ends the motion
    // (this loop lost 46 of its first 125 commands on this project's VM; 3 runs of 4 tripped
    // the reflex).
    config.controller.min_command_success_rate = 0.0;
    let [robot_port, gripper_port] = igrasp_tests::harness::free_ports();
    let mut robot = igrasp_tests::harness::Spawned::start(
        &igrasp_tests::harness::workspace_bin("sim"),
        &[
            "fci-robot",
            "--robot-port",
            &robot_port,
            "--gripper-port",
            &gripper_port,
            "--lockstep",
        ],
        &unique_prefix("alloc_fci"),
    );
    robot.wait_ready();
    let mut fci = config.controller.fci.clone();
    fci.robot_address = format!("127.0.0.1:{robot_port}");
    let client = controller::fci::connect(&fci).unwrap();
    controller::realtime_audit::set_ordinary_scheduler().unwrap();
    let mut queues = Queues::new();
    let (rt, mut io) = queues.split();
    let machine = ControlStateMachine::new(&config).unwrap();
    let mut step = controller::fci::CallbackStep::new(machine, rt, &config.controller.fci).unwrap();
    let mut point = Some(
        MotionPlanner::new(&config)
            .unwrap()
            .plan(&point_request(3), &config.robot.home_q_rad, &[])
            .unwrap(),
    );
    const FROM: u64 = 300;
    let (mut k, mut at_from, mut counted) = (0u64, (0, 0), None);
    let mut seen = Vec::with_capacity(256);
    client
        .control_torques(
            |state, _| {
                // Counted from one callback's entry to a later one's: everything this thread
                // did in between, franka-rs's loop (UDP send and receive) and the step.
                k += 1;
                if k == FROM {
                    at_from = (allocations(), frees());
                }
                if k == FROM + CYCLES {
                    counted = Some((allocations() - at_from.0, frees() - at_from.1));
                }
                if k == 200
                    && let Some(m) = point.take()
                {
                    let _ = io.commands.enqueue(Command::Start(m));
                }
                // The controller's own callback body; "running" until the window has passed,
                // then the thread ending (the motion finishes once the arm is at rest).
                let running = k < FROM + CYCLES;
                let t = step.torques(state, controller::fci::HandReading::default(), running);
                while let Some(e) = io.events.dequeue() {
                    if seen.len() < seen.capacity() {
                        seen.push(e);
                    }
                }
                while io.snapshots.dequeue().is_some() {}
                t
            },
            true,
            MAX_CUTOFF_FREQUENCY,
        )
        .unwrap();
    assert_eq!(
        counted,
        Some((0, 0)),
        "allocated or freed in the loop: {seen:?}"
    );
    assert!(
        seen.iter()
            .any(|e| matches!(e, Event::Finished { request_id: 3, .. })),
        "the motion ran inside the window: {seen:?}"
    );
    assert!(step.thread().counters().cycles >= FROM + CYCLES);
}
