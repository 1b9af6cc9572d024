//! The controller process's non-real-time side: the request, stop, grounding, status and state
//! services around the [`Dispatcher`], the planning thread's results, the watch over the control
//! thread and the robot's calls, and the stop an exiting controller makes. What it decides it
//! hands to the control thread through the queues ([`IoEnds`]); a failed send is logged, never
//! the end of the process, for the control thread must go on holding the arm.

use super::{
    ArmSide, Dispatcher, IdentifiedLoad, IoEnds, Line, Liveness, Output, Watchdog,
    controller_state, log_event,
};
use crate::Command;
use crate::planning::{PlanFailure, Planning};
use crate::state_machine::Snapshot;
use core::time::Duration;
use node::ipc::{Ipc, IpcError, Publisher, Subscriber};
use robot_model::{ArmChain, ModelError, PANDA};
use shm_types::{
    ControllerState, FailureReason, GroundingResult, MotionRequest, MotionState, MotionStatus,
    Pose, StopRequest, monotonic_now_ns,
};
use std::collections::VecDeque;

/// How often the controller state is published when nothing changes, ns.
pub const STATE_PERIOD_NS: u64 = 50_000_000;
/// The request id of the stop an exiting controller makes.
pub const EXIT_STOP_ID: u64 = u64::MAX;
/// How long an exiting controller waits for the arm to come to rest.
pub const EXIT_STOP_TIMEOUT: Duration = Duration::from_millis(1000);
/// How long after it is told to end the controller waits for its control thread; with its
/// log written out ([`node::process::LOG_FLUSH_TIMEOUT`]) the process is gone within 2 s,
/// whatever its threads do, naming what hung.
pub const EXIT_TIMEOUT: Duration = Duration::from_millis(1700);
/// What of [`EXIT_TIMEOUT`] is left for the control thread once its connection is cut.
pub const EXIT_CUT_GRACE: Duration = Duration::from_millis(400);
/// A call to the robot that has waited this long at exit is a hang, not the next state on its
/// way: its connection is cut.
pub const EXIT_HUNG_CALL: Duration = Duration::from_millis(100);

/// Why the non-real-time side could not open.
#[derive(Debug, thiserror::Error)]
pub enum IoSideError {
    /// A service could not be opened.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The arm's model did not load.
    #[error("the arm's model: {0}")]
    Model(#[from] ModelError),
}

/// The non-real-time side: services, dispatcher, and what it remembers between polls.
pub struct IoSide {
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
    /// Opens the services on `ipc` around `arm`, with `config`.
    pub fn open(
        ipc: &Ipc,
        arm: ArmSide,
        config: &igrasp_config::Config,
    ) -> Result<Self, IoSideError> {
        Ok(Self {
            requests: ipc.subscriber()?,
            stops: ipc.subscriber()?,
            groundings: ipc.subscriber()?,
            statuses: ipc.publisher()?,
            state_out: ipc.publisher()?,
            arm,
            chain: PANDA.chain()?,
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

    /// One turn: what arrived on the services, what the control thread reported, the watch;
    /// then everything decided is carried out (even after an error, a stop above all).
    pub fn poll(&mut self, planning: &Planning, io: &mut IoEnds<'_>) -> Result<(), IpcError> {
        let mut outputs = Vec::new();
        let received = self.receive(planning, &mut outputs);
        outputs.extend(self.drain(io));
        self.watch(io.liveness, &mut outputs);
        // Whatever was decided before an error is carried out (a stop above all).
        self.handle(outputs, planning, io);
        received
    }

    fn receive(&mut self, planning: &Planning, outputs: &mut Vec<Output>) -> Result<(), IpcError> {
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
    pub fn await_end<T>(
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
        match super::scene::objects_of(g, &self.camera_in_base, monotonic_now_ns()) {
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

    /// The motion requests' gate: what was received and refused.
    pub fn requests(&self) -> impl core::fmt::Display + '_ {
        self.requests.gate()
    }

    /// Every load identified in the hand since start.
    pub fn loads_identified(&self) -> &[IdentifiedLoad] {
        self.dispatcher.loads_identified()
    }

    /// Stops the arm and waits (at most [`EXIT_STOP_TIMEOUT`]) until it is at rest.
    pub fn stop_before_exit(&mut self, planning: &Planning, io: &mut IoEnds<'_>) {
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
