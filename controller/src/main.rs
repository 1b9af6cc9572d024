//! The controller process. The control thread answers every arm state (nothing but control,
//! see `controller::runtime`); this thread opens the request, status and gripper services, runs
//! the dispatcher and the planning thread, and publishes and logs what the control thread did.

use clap::Parser;
use controller::fci::{HandShared, run_fci_control_thread};
use controller::planning::{PlanFailure, Planning};
use controller::runtime::{
    ArmSide, Dispatcher, IoEnds, Line, Liveness, Output, Queues, Watchdog, controller_state,
    log_event, run_control_thread,
};
use controller::state_machine::Snapshot;
use controller::{Command, ControlStateMachine};
use core::sync::atomic::{AtomicBool, Ordering};
use core::time::Duration;
use igrasp_config::ControllerBackend;
use node::ipc::{Ipc, Publisher, Subscriber};
use node::process::{CommonArgs, Process, ProcessError, ReportArg, exit_with};
use robot_model::{ArmChain, PANDA};
use shm_types::{
    ControllerState, FailureReason, GroundingResult, MotionRequest, MotionState, MotionStatus,
    Pose, StopRequest, monotonic_now_ns,
};
use std::collections::VecDeque;
use std::process::ExitCode;
use std::sync::Arc;

/// The 1 kHz Panda joint-impedance controller.
#[derive(Parser)]
#[command(version)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    #[command(flatten)]
    report: ReportArg,
    /// The arm to drive, instead of `[controller] backend`.
    #[arg(long, value_parser = ["shm", "fci"])]
    backend: Option<String>,
    /// The robot's address (host or host:port), instead of `[controller.fci] robot_address`.
    #[arg(long, value_name = "ADDRESS")]
    robot: Option<String>,
    /// The hand's address, instead of `[controller.fci] gripper_address`.
    #[arg(long, value_name = "ADDRESS")]
    gripper: Option<String>,
}

impl Args {
    /// The command line's choices over the configuration's.
    fn override_config(&self, config: &mut igrasp_config::Config) {
        let c = &mut config.controller;
        match self.backend.as_deref() {
            Some("fci") => c.backend = ControllerBackend::Fci,
            Some(_) => c.backend = ControllerBackend::Shm,
            None => {}
        }
        if let Some(a) = &self.robot {
            c.fci.robot_address.clone_from(a);
        }
        if let Some(a) = &self.gripper {
            c.fci.gripper_address.clone_from(a);
        }
    }
}

/// How often the controller state is published when nothing changes, ns.
const STATE_PERIOD_NS: u64 = 50_000_000;
/// The request id of the stop an exiting controller makes.
const EXIT_STOP_ID: u64 = u64::MAX;
/// How long an exiting controller waits for the arm to come to rest.
const EXIT_STOP_TIMEOUT: Duration = Duration::from_millis(1000);
/// How long after it is told to end the controller waits for its control thread; with its
/// log written out ([`node::process::LOG_FLUSH_TIMEOUT`]) the process is gone within 2 s,
/// whatever its threads do, naming what hung.
const EXIT_TIMEOUT: Duration = Duration::from_millis(1700);
/// What of [`EXIT_TIMEOUT`] is left for the control thread once its connection is cut.
const EXIT_CUT_GRACE: Duration = Duration::from_millis(400);
/// A call to the robot that has waited this long at exit is a hang, not the next state on its
/// way: its connection is cut.
const EXIT_HUNG_CALL: Duration = Duration::from_millis(100);

fn main() -> ExitCode {
    exit_with(run(&Args::parse()))
}

fn other(e: impl std::fmt::Display) -> ProcessError {
    ProcessError::Other(e.to_string())
}

fn run(args: &Args) -> Result<(), ProcessError> {
    let mut p = Process::start("controller", &args.common)?;
    if let Ok(us) = std::env::var(controller::runtime::PAD_COMPUTE_ENV) {
        tracing::warn!(
            "{} = {us}: every command is sent {us} us late (a test's slow controller)",
            controller::runtime::PAD_COMPUTE_ENV
        );
    }
    args.override_config(&mut p.config);
    if p.config.controller.backend == ControllerBackend::Fci {
        let pad = std::env::var(controller::runtime::PAD_COMPUTE_ENV).ok();
        controller::fci::refuse_test_settings(&p.config, pad.as_deref()).map_err(other)?;
        controller::fci::audit_realtime(&p.config).map_err(other)?;
    }
    let hand = Arc::new(HandShared::default());
    let arm = ArmSide::open(&p.config, &p.ipc, &hand)?;
    let mut side = IoSide::open(&p.ipc, arm, &p.config)?;
    let planning = Planning::spawn(&p.config).map_err(other)?;
    let machine = ControlStateMachine::new(&p.config).map_err(other)?;
    let mut queues = Queues::new();
    let (rt_ends, mut io) = queues.split();
    let running = AtomicBool::new(true);

    std::thread::scope(|scope| {
        let control = std::thread::Builder::new()
            .name("control".into())
            .spawn_scoped(scope, || {
                let report = match p.config.controller.backend {
                    ControllerBackend::Shm => {
                        run_control_thread(&p.config, machine, rt_ends, &running).map_err(other)
                    }
                    ControllerBackend::Fci => {
                        run_fci_control_thread(&p.config, machine, rt_ends, &running, &hand)
                            .map_err(other)
                    }
                };
                running.store(false, Ordering::Relaxed);
                report
            })
            .map_err(other)?;
        p.ready();
        let mut outcome = Ok(());
        while running.load(Ordering::Relaxed) && p.ipc.wait(Duration::from_millis(1)) {
            if let Err(e) = side.poll(&planning, &mut io) {
                outcome = Err(e);
                break;
            }
        }
        let leaving = std::time::Instant::now();
        // Leaving: bring a moving arm to rest first rather than abandon it to its reflexes.
        if running.load(Ordering::Relaxed) {
            side.stop_before_exit(&planning, &mut io);
        }
        running.store(false, Ordering::Relaxed);
        let cut = side.await_end(&control, io.liveness, leaving + EXIT_TIMEOUT);
        if !control.is_finished() {
            let why = match cut {
                Some(call) => {
                    format!("it waited on the robot in {call}, even once its connection was cut")
                }
                None => "it hangs".to_owned(),
            };
            tracing::error!(
                "the control thread did not end within {EXIT_TIMEOUT:?}: {why}; exiting"
            );
            node::process::flush_logs();
            std::process::exit(1);
        }
        let report = control
            .join()
            .map_err(|_| other("the control thread panicked"))??;
        if let Some(call) = cut {
            outcome = outcome.and(Err(other(format!(
                "at exit the control thread still waited on the robot in {call}: its connection was cut"
            ))));
        }
        tracing::info!(
            cycles = report.counters.cycles,
            rejected = report.rejected,
            skipped = report.skipped,
            events_dropped = report.counters.events_dropped,
            realtime = ?report.realtime,
            requests = %side.requests.gate(),
            "stopped"
        );
        tracing::info!("latency {}", report.reaction);
        tracing::info!("latency {}", report.compute);
        args.report.write(&serde_json::json!({
            "cycles": report.counters.cycles,
            "rejected_states": report.rejected,
            "skipped_states": report.skipped,
            "events_dropped": report.counters.events_dropped,
            "realtime": format!("{:?}", report.realtime),
            "state_to_command": report.reaction.summary_json(),
            "compute": report.compute.summary_json(),
            "loads_identified": side.dispatcher.loads_identified(),
        }))?;
        outcome
    })
}

/// The non-real-time side: services, dispatcher, and what it remembers between polls.
struct IoSide {
    requests: Subscriber<MotionRequest>,
    stops: Subscriber<StopRequest>,
    groundings: Subscriber<GroundingResult>,
    statuses: Publisher<MotionStatus>,
    state_out: Publisher<ControllerState>,
    arm: ArmSide,
    chain: ArmChain,
    dispatcher: Dispatcher,
    backlog: VecDeque<Command>,
    snapshot: Option<Snapshot>,
    last_state_ns: u64,
    planning_lost: bool,
    watchdog: Watchdog,
    /// The camera's pose in the base frame, from this host's configuration.
    camera_in_base: Pose,
    /// Groundings refused for another camera pose.
    refused_groundings: u64,
}

impl IoSide {
    fn open(ipc: &Ipc, arm: ArmSide, config: &igrasp_config::Config) -> Result<Self, ProcessError> {
        Ok(Self {
            requests: ipc.subscriber()?,
            stops: ipc.subscriber()?,
            groundings: ipc.subscriber()?,
            statuses: ipc.publisher()?,
            state_out: ipc.publisher()?,
            arm,
            chain: PANDA.chain().map_err(other)?,
            dispatcher: Dispatcher::with_scene_age(config.controller.max_scene_age_s),
            backlog: VecDeque::new(),
            snapshot: None,
            last_state_ns: 0,
            planning_lost: false,
            watchdog: Watchdog::new(config.controller.control_stall_timeout_ms),
            camera_in_base: {
                let c = &config.camera.camera_in_base;
                Pose {
                    translation_m: c.translation_m,
                    rotation_xyzw: c.rotation_xyzw,
                }
            },
            refused_groundings: 0,
        })
    }

    fn poll(&mut self, planning: &Planning, io: &mut IoEnds<'_>) -> Result<(), ProcessError> {
        let mut outputs = Vec::new();
        let received = self.receive(planning, &mut outputs);
        outputs.extend(self.drain(io));
        self.watch(io.liveness, &mut outputs);
        // Whatever was decided before an error is carried out (a stop above all).
        self.handle(outputs, planning, io);
        received
    }

    fn receive(
        &mut self,
        planning: &Planning,
        outputs: &mut Vec<Output>,
    ) -> Result<(), ProcessError> {
        // The scene first (a request is planned among the objects seen with it), then requests,
        // then stops: a stop cancels everything that arrived before it in this poll (and,
        // conservatively, anything that arrived in the same poll).
        if let Some(g) = self.groundings.receive_latest()? {
            self.see(&g);
        }
        while let Some(r) = self.requests.receive()? {
            tracing::info!(request = r.request_id, kind = ?r.kind(), "motion requested");
            outputs.extend(self.dispatcher.on_request(&r));
        }
        while let Some(s) = self.stops.receive()? {
            tracing::info!(request = s.request_id, "stop requested");
            outputs.extend(self.dispatcher.on_stop(&s));
        }
        loop {
            match planning.poll() {
                Ok(Some((epoch, plan))) => outputs.extend(self.dispatcher.on_plan(epoch, plan)),
                Ok(None) => break,
                Err(e) => {
                    // The planning thread died: the request it had is answered, the arm stays
                    // held, and every later motion is refused by `submit`.
                    if let Some(request_id) = self.dispatcher.in_flight() {
                        let failure = PlanFailure {
                            request_id,
                            reason: FailureReason::ControllerFault,
                            detail: e.to_string(),
                        };
                        let epoch = self.dispatcher.epoch();
                        outputs.extend(self.dispatcher.on_plan(epoch, Err(failure)));
                    }
                    if !self.planning_lost {
                        tracing::error!("{e}");
                        self.planning_lost = true;
                    }
                    break;
                }
            }
        }
        Ok(())
    }

    /// A control thread that stalled, or a call to the robot or the hand past its deadline: the
    /// fault latched here at once, and the connection concerned cut so the call fails.
    fn watch(&mut self, liveness: &Liveness, outputs: &mut Vec<Output>) {
        let now = monotonic_now_ns();
        let heard = self.arm.hand_heard();
        let calls = self.arm.hand_calls();
        let Some(alarm) = self.watchdog.check(liveness, &calls, heard, now) else {
            return;
        };
        let cut = self.arm.cut(alarm.line);
        if !alarm.latch {
            return tracing::warn!(cut, "still no answer: {}", alarm.fault);
        }
        tracing::error!(
            code = alarm.fault.code.name(),
            cut,
            "fault: {}",
            alarm.fault
        );
        outputs.extend(self.dispatcher.on_io_fault(alarm.fault));
    }

    /// Waits until `deadline` for the control thread to end; with [`EXIT_CUT_GRACE`] left and
    /// the thread still in a call to the robot, cuts its connection. Returns the call cut.
    fn await_end<T>(
        &self,
        control: &std::thread::ScopedJoinHandle<'_, T>,
        liveness: &Liveness,
        deadline: std::time::Instant,
    ) -> Option<&'static str> {
        let mut cut = None;
        let hung = EXIT_HUNG_CALL.as_nanos() as u64;
        while !control.is_finished() && std::time::Instant::now() < deadline {
            let late = std::time::Instant::now() + EXIT_CUT_GRACE >= deadline;
            let waiting = liveness.arm.waiting(monotonic_now_ns());
            if let Some((call, _)) = waiting.filter(|&(_, ns)| late && cut.is_none() && ns > hung) {
                tracing::warn!(
                    "the control thread still waits on the robot in {}: cutting its connection",
                    call.name()
                );
                self.arm.cut(Line::Arm);
                cut = Some(call.name());
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        cut
    }

    /// A grounding's objects, for the dispatcher's scene; one placed with another camera
    /// pose than this host's is refused (its objects are not where the arm would avoid them).
    fn see(&mut self, g: &GroundingResult) {
        match controller::runtime::scene::objects_of(g, &self.camera_in_base, monotonic_now_ns()) {
            Ok((obstacles, seen_ns)) => self.dispatcher.on_grounding(obstacles, seen_ns),
            Err(why) => {
                self.dispatcher.on_refused_grounding(why.clone());
                self.refused_groundings += 1;
                if self.refused_groundings.is_power_of_two() {
                    let refused = self.refused_groundings;
                    tracing::error!(refused, "grounding refused: {why}");
                }
            }
        }
    }

    /// What the control thread reported since the last poll.
    fn drain(&mut self, io: &mut IoEnds<'_>) -> Vec<Output> {
        let mut outputs = Vec::new();
        while let Some(e) = io.events.dequeue() {
            log_event(&e);
            outputs.extend(self.dispatcher.on_event(&e));
        }
        while let Some(s) = io.snapshots.dequeue() {
            self.dispatcher.on_snapshot(&s);
            self.snapshot = Some(s);
        }
        // Finished plans are freed here, off the control path.
        while io.retired.dequeue().is_some() {}
        outputs
    }

    /// Publishes and hands on `outputs`. A failed send is logged, never the end of the process:
    /// the control thread must go on holding the arm.
    fn handle(&mut self, outputs: Vec<Output>, planning: &Planning, io: &mut IoEnds<'_>) {
        let mut publish_state = false;
        let mut pending = VecDeque::from(outputs);
        while let Some(output) = pending.pop_front() {
            match output {
                Output::Status(s) => {
                    let (state, reason) = (s.state().ok(), s.reason().ok());
                    tracing::info!(
                        request = s.request_id,
                        state = %state.map_or("?".into(), |x| format!("{x:?}")),
                        reason = %reason.map_or("?".into(), |x| format!("{x:?}")),
                        detail = s.detail.as_str(),
                        "motion status"
                    );
                    report(self.statuses.send(s).map(drop), "motion status");
                }
                Output::Gripper(g) => report(self.arm.gripper(g), "gripper command"),
                Output::Plan {
                    request,
                    from_q,
                    epoch,
                    world,
                } => {
                    if let Err(e) = planning.submit(request, from_q, epoch, world) {
                        let refused = PlanFailure {
                            request_id: request.request_id,
                            reason: FailureReason::Rejected,
                            detail: e.to_string(),
                        };
                        pending.extend(self.dispatcher.on_plan(epoch, Err(refused)));
                    }
                }
                Output::Control(c) => self.backlog.push_back(c),
                Output::RecoverArm(r) => {
                    tracing::info!("asking the arm to recover");
                    report(self.arm.recover(r), "arm recovery");
                }
                Output::PublishState => publish_state = true,
            }
        }
        // The control thread drains its queue every poll; a full queue waits here, in order.
        while let Some(c) = self.backlog.pop_front() {
            if let Err(c) = io.commands.enqueue(c) {
                self.backlog.push_front(c);
                break;
            }
        }
        let now = monotonic_now_ns();
        // A fault latched here is shown even before the control thread was ever heard.
        let unheard = self.dispatcher.fault().map(|_| Snapshot::unheard());
        if let Some(s) = &self.snapshot.or(unheard)
            && (publish_state || now.saturating_sub(self.last_state_ns) > STATE_PERIOD_NS)
        {
            let state = controller_state(s, &self.chain, self.dispatcher.fault());
            report(self.state_out.send(state).map(drop), "controller state");
            self.last_state_ns = now;
        }
    }

    /// Stops the arm and waits (at most [`EXIT_STOP_TIMEOUT`]) until it is at rest.
    fn stop_before_exit(&mut self, planning: &Planning, io: &mut IoEnds<'_>) {
        // A faulted controller is already on its own stop profile (or the arm has braked),
        // and answers no stop request.
        if self
            .snapshot
            .is_some_and(|s| s.mode == shm_types::ControllerMode::Fault)
        {
            return tracing::info!("in a fault: the fault's own stop brings the arm to rest");
        }
        let stop = StopRequest {
            request_id: EXIT_STOP_ID,
            stamp_ns: monotonic_now_ns(),
            ..Default::default()
        };
        let outputs = self.dispatcher.on_stop(&stop);
        self.handle(outputs, planning, io);
        let deadline = std::time::Instant::now() + EXIT_STOP_TIMEOUT;
        while std::time::Instant::now() < deadline {
            // A hang meanwhile is latched as any other (and the stop waits no more for it).
            let mut alarms = Vec::new();
            self.watch(io.liveness, &mut alarms);
            self.handle(alarms, planning, io);
            let outputs = self.drain(io);
            let done = outputs.iter().find_map(|o| match o {
                Output::Status(s) if s.request_id == EXIT_STOP_ID => Some(s.state()),
                _ => None,
            });
            self.handle(outputs, planning, io);
            match done {
                Some(Ok(MotionState::Done)) => return tracing::info!("at rest; stopping"),
                Some(_) => return tracing::warn!("the arm was not seen at rest; stopping"),
                None => {}
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        tracing::warn!("the arm did not come to rest before the exit");
    }
}

/// Logs a failed send (the process goes on: the arm must stay controlled).
fn report<E: std::fmt::Display>(result: Result<(), E>, what: &str) {
    if let Err(e) = result {
        tracing::error!("cannot publish the {what}: {e}");
    }
}
