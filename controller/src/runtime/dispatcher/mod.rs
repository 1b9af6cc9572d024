//! The non-real-time half of the controller, as a pure type: motion and stop requests in,
//! plan jobs and commands for the control thread out; the control thread's events in, statuses,
//! gripper commands and arm recoveries out. No I/O: `main` publishes what it returns.
//!
//! Rules: a motion is planned only from the configuration the controller holds at rest, so it
//! starts exactly where the arm is; a request that arrives while a motion runs first stops it
//! (jerk-bounded) and is planned from where the arm came to rest; an operator's stop cancels every
//! queued and in-flight plan (a plan that comes back from an older epoch is discarded) and every
//! pending recovery, is reported done only at rest, and stays in force: every motion request is
//! refused until a resume; in a fault every motion request is refused until a recovery. A
//! request that comes while a preemption brakes waits for its end; a plan that starts there
//! makes way for it in turn.
//!
//! Where the motions stand is two explicit states ([`phase`]): the motion handed to the
//! control thread (holding, starting, running, braking) and the request after it (planning,
//! waiting); the fault and the operator's stop are latches beside them.

mod phase;

use super::scene::Scene;
use crate::collision::Obstacle;
use crate::motion::GRASP_EPSILON_M;
use crate::planning::{PlanFailure, PlanWorld};
use crate::state_machine::{
    Command, Event, FaultRecord, LOAD_TAKE_TIMEOUT_S, Motion, Outcome, Refusal, Snapshot,
};
use phase::{ArmMotion, Handed, NextRequest};
use robot_model::DOF;
use shm_types::{
    ArmRecovery, ControllerMode, FailureReason, GripperAction, GripperCommand, LatencyTrail,
    MotionKind, MotionRequest, MotionState, MotionStatus, Stage, StopRequest, Text,
    monotonic_now_ns,
};

/// Requests whose latency trails are remembered at once (the oldest is forgotten beyond).
pub const TRAIL_CAPACITY: usize = 32;

/// Something to publish or hand on.
#[derive(Debug)]
pub enum Output {
    /// Publish a motion status.
    Status(MotionStatus),
    /// Publish a gripper command.
    Gripper(GripperCommand),
    /// Plan `request` from `from_q` (rad) on the planning thread, tagged with `epoch`, in
    /// `world`.
    Plan {
        /// The request.
        request: MotionRequest,
        /// Where the motion starts, rad.
        from_q: [f64; DOF],
        /// The cancellation epoch it belongs to.
        epoch: u64,
        /// What the plan keeps clear of.
        world: PlanWorld,
    },
    /// Hand a command to the control thread.
    Control(Command),
    /// Publish an arm recovery request.
    RecoverArm(ArmRecovery),
    /// The mode changed: publish the controller state now.
    PublishState,
}

/// The dispatcher's memory.
#[derive(Debug, Default)]
pub struct Dispatcher {
    trails: heapless::Vec<(u64, LatencyTrail), TRAIL_CAPACITY>,
    hold_q: Option<[f64; DOF]>,
    fault: Option<FaultRecord>,
    /// The motion handed to the control thread.
    motion: ArmMotion,
    /// The request after it.
    next: NextRequest,
    /// Whether the latest snapshot's hand reported an object grasped.
    hand_grasped: bool,
    /// The operator's stop in force (until the control thread reports a resume).
    stopped_by: Option<u64>,
    /// Resumes waiting for the control thread, each with the stops sent before it.
    pending_resumes: Vec<(u64, u64)>,
    /// Stops sent to the control thread so far.
    stops_sent: u64,
    /// Stops waiting for rest.
    pending_stops: Vec<u64>,
    /// Recoveries waiting for the arm.
    pending_recoveries: Vec<u64>,
    /// Faults the control thread has reported (a recovery names how many it knew of).
    faults_seen: u64,
    /// A request re-planned once because the held configuration moved meanwhile.
    replanned: Option<u64>,
    epoch: u64,
    next_gripper_id: u64,
    next_recovery_id: u64,
    /// Every load identified in the hand since start, for the report.
    loads: Vec<IdentifiedLoad>,
    /// The objects around the arm and the one in the hand.
    scene: Scene,
    /// The motion this side answered when it latched a fault of its own (not answered again
    /// when the control thread reports it aborted).
    answered_by_io: Option<u64>,
}

/// A load identified in the hand after a grasp's lift.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct IdentifiedLoad {
    /// The grasp's request.
    pub request_id: u64,
    /// Mass, kg.
    pub mass_kg: f64,
    /// The largest joint torque a point mass at the TCP does not explain, Nm.
    pub residual_nm: f64,
    /// Whether it was held as the load (false: noise, or beyond the rated payload).
    pub held: bool,
}

/// What a refused request's status says.
fn refusal_detail(why: Refusal) -> String {
    match why {
        Refusal::InFault(code) => {
            format!(
                "the controller is in a fault ({}); recover first",
                code.name()
            )
        }
        Refusal::Busy => "another motion is running; stop it first".to_owned(),
        Refusal::NoArm => "no arm state yet".to_owned(),
        Refusal::Stopped => {
            "an operator's stop is in force: resume first (igrasp arm resume)".to_owned()
        }
        Refusal::StaleRecovery => {
            "a newer fault was raised after this recovery was asked: look at it and recover again"
                .to_owned()
        }
        Refusal::RecoveryImpossible { why } => {
            format!("the arm cannot recover now: {why}; recover again once it can")
        }
        Refusal::StartMismatch { joint, by_rad } => format!(
            "the plan starts {by_rad:.2e} rad away from the held configuration at joint {joint}"
        ),
    }
}

fn status(
    request_id: u64,
    state: MotionState,
    reason: FailureReason,
    detail: &str,
    mut trail: LatencyTrail,
) -> Output {
    trail.stamp(match state {
        MotionState::Running => Stage::MotionStarted,
        _ => Stage::MotionDone,
    });
    Output::Status(MotionStatus {
        request_id,
        stamp_ns: monotonic_now_ns(),
        progress: if state == MotionState::Running {
            0.0
        } else {
            1.0
        },
        trail,
        state: state as u8,
        reason: reason as u8,
        detail: Text::new(detail),
        ..Default::default()
    })
}

/// The words for how a motion ended.
pub fn describe(outcome: &Outcome) -> (MotionState, FailureReason, String) {
    match *outcome {
        Outcome::Done => (MotionState::Done, FailureReason::None, "done".into()),
        Outcome::NotReached { joint, error_rad } => (
            MotionState::Failed,
            FailureReason::ControllerFault,
            format!("the arm did not reach the goal: joint {joint} is {error_rad:.3} rad off"),
        ),
        Outcome::GraspMissed {
            width_m,
            expected_m,
            grasped,
        } => (
            MotionState::Failed,
            FailureReason::GraspMissed,
            format!(
                "grasp missed: fingers stopped at {width_m:.4} m, expected {expected_m:.4} ± {GRASP_EPSILON_M} m{}",
                if grasped { "" } else { " (nothing held)" }
            ),
        ),
        Outcome::GripperNotOpen { width_m, needed_m } => (
            MotionState::Failed,
            FailureReason::ControllerFault,
            format!("the gripper did not open: {width_m:.4} m, the approach needs {needed_m:.4} m"),
        ),
        Outcome::LoadUnclear {
            mass_kg,
            residual_nm,
            fastest_rad_per_s,
        } => (
            MotionState::Failed,
            FailureReason::ControllerFault,
            format!(
                "weighing the object gave no load to carry ({mass_kg:.3} kg, {residual_nm:.2} Nm unexplained, the arm at up to {fastest_rad_per_s:.3} rad/s): holding where it was weighed"
            ),
        ),
        Outcome::TareUnclear { fastest_rad_per_s } => (
            MotionState::Failed,
            FailureReason::ControllerFault,
            format!(
                "the arm did not hold still to weigh the empty hand (up to {fastest_rad_per_s:.3} rad/s): holding at the pre-grasp"
            ),
        ),
        Outcome::LoadNotTaken { mass_kg } => (
            MotionState::Failed,
            FailureReason::ControllerFault,
            format!(
                "the arm did not take the load in the hand ({mass_kg:.3} kg) within {LOAD_TAKE_TIMEOUT_S} s"
            ),
        ),
    }
}

impl Dispatcher {
    /// A dispatcher that knows nothing yet, refusing plans in a scene older than 2 s.
    pub fn new() -> Self {
        Self::default()
    }

    /// A dispatcher that knows nothing yet, refusing plans in a scene older than `max_age_s`.
    pub fn with_scene_age(max_age_s: f64) -> Self {
        Self {
            scene: Scene::new(max_age_s),
            ..Self::default()
        }
    }

    /// Every load identified in the hand since start.
    pub fn loads_identified(&self) -> &[IdentifiedLoad] {
        &self.loads
    }

    /// The operator's stop in force, if any (until a resume).
    pub fn stopped_by(&self) -> Option<u64> {
        self.stopped_by
    }

    /// The configuration held at rest, if known.
    pub fn hold_q(&self) -> Option<[f64; DOF]> {
        self.hold_q
    }

    /// The request on the planning thread, if any.
    pub fn in_flight(&self) -> Option<u64> {
        self.next.planning().map(|r| r.request_id)
    }

    /// The cancellation epoch: plans tagged with an older one are discarded.
    pub fn epoch(&self) -> u64 {
        self.epoch
    }

    fn remember(&mut self, request_id: u64, trail: LatencyTrail) {
        if self.trails.is_full() {
            self.trails.remove(0);
        }
        let _ = self.trails.push((request_id, trail));
    }

    /// The stamps of a request that has ended, forgetting them (default if unknown).
    fn take_trail(&mut self, request_id: u64) -> LatencyTrail {
        match self.trails.iter().position(|(r, _)| *r == request_id) {
            Some(i) => self.trails.remove(i).1,
            None => LatencyTrail::default(),
        }
    }

    fn trail_of(&self, request_id: u64) -> LatencyTrail {
        self.trails
            .iter()
            .find(|(r, _)| *r == request_id)
            .map_or_else(LatencyTrail::default, |(_, t)| *t)
    }

    /// Puts `request` on the planning thread, from `from_q` (rad), in the current epoch and
    /// the scene known now; refuses it (`stale_scene`) when that scene is too old.
    fn plan(&mut self, request: MotionRequest, from_q: [f64; DOF]) -> Output {
        match self.scene.world_for(&request, monotonic_now_ns()) {
            Ok(world) => {
                self.next = NextRequest::Planning(request);
                Output::Plan {
                    request,
                    from_q,
                    epoch: self.epoch,
                    world,
                }
            }
            Err(why) => self.fail(
                request.request_id,
                FailureReason::StaleScene,
                &why.to_string(),
            ),
        }
    }

    /// A grounding's objects, seen at `seen_ns` (CLOCK_MONOTONIC ns): what later plans keep
    /// clear of.
    pub fn on_grounding(&mut self, obstacles: Vec<Obstacle>, seen_ns: u64) {
        self.scene.see(obstacles, seen_ns);
    }

    /// A grounding refused, `why`: nothing is planned until a good one comes.
    pub fn on_refused_grounding(&mut self, why: String) {
        self.scene.refuse(why);
    }

    /// The object in the hand, if the controller knows of one.
    pub fn held(&self) -> Option<&crate::collision::HeldObject> {
        self.scene.held()
    }

    fn fail(&mut self, request_id: u64, reason: FailureReason, detail: &str) -> Output {
        let trail = self.take_trail(request_id);
        status(request_id, MotionState::Failed, reason, detail, trail)
    }

    /// The recoveries that the attempt for `request_id` answered, taken from those pending:
    /// every one asked up to and including it. The control thread applies them in the order
    /// they were asked, so one asked later (still queued to it) waits for an answer of its own;
    /// none when `request_id` was answered already (a duplicate is not answered twice).
    fn answered_recoveries(&mut self, request_id: u64) -> Vec<u64> {
        match self
            .pending_recoveries
            .iter()
            .position(|&r| r == request_id)
        {
            Some(k) => self.pending_recoveries.drain(..=k).collect(),
            None => Vec::new(),
        }
    }

    /// Cancels the queued and in-flight requests, reporting them with `detail`.
    fn cancel_queued(&mut self, reason: FailureReason, detail: &str, out: &mut Vec<Output>) {
        self.epoch += 1;
        if let Some(request) = self.next.take() {
            out.push(self.fail(request.request_id, reason, detail));
        }
    }

    /// A motion request from the planner or an operator.
    pub fn on_request(&mut self, request: &MotionRequest) -> Vec<Output> {
        let mut out = Vec::new();
        let mut trail = request.trail;
        trail.stamp(Stage::MotionAccepted);
        let id = request.request_id;
        match request.kind() {
            Ok(MotionKind::Stop) => return self.stop(id, trail),
            Ok(MotionKind::Recover) => {
                self.remember(id, trail);
                self.pending_recoveries.push(id);
                out.push(Output::Control(Command::Recover {
                    request_id: id,
                    faults_seen: self.faults_seen,
                    asked_ns: monotonic_now_ns(),
                }));
                return out;
            }
            Ok(MotionKind::Resume) => {
                self.remember(id, trail);
                self.pending_resumes.push((id, self.stops_sent));
                out.push(Output::Control(Command::Resume { request_id: id }));
                return out;
            }
            Ok(_) => {}
            Err(e) => {
                out.push(status(
                    id,
                    MotionState::Failed,
                    FailureReason::Rejected,
                    &e.to_string(),
                    trail,
                ));
                return out;
            }
        }
        self.remember(id, trail);
        if let Some(f) = self.fault {
            // A fault, not the request, is why: the caller must not simply try another motion.
            let detail = format!("the controller is in a fault ({f}); recover first");
            out.push(self.fail(id, FailureReason::ControllerFault, &detail));
            return out;
        }
        if let Some(stop) = self.stopped_by {
            let detail = format!(
                "stopped by stop {stop}: {}",
                refusal_detail(Refusal::Stopped)
            );
            out.push(self.fail(id, FailureReason::Stopped, &detail));
            return out;
        }
        let Some(from_q) = self.hold_q else {
            out.push(self.fail(id, FailureReason::ControllerFault, "no arm state yet"));
            return out;
        };
        let superseded = format!("superseded by request {id}");
        self.cancel_queued(FailureReason::Preempted, &superseded, &mut out);
        if !self.motion.busy() {
            out.push(self.plan(*request, from_q));
            return out;
        }
        self.next = NextRequest::Waiting(*request);
        // What runs or starts makes way; a braking under way goes on, for the first request.
        if !self.motion.braking() {
            self.motion = self.motion.braked(Some(id));
            out.push(Output::Control(Command::Preempt));
        }
        out
    }

    /// A stop request (from its own, lossless service, or a `Stop` motion request).
    pub fn on_stop(&mut self, stop: &StopRequest) -> Vec<Output> {
        let mut trail = stop.trail;
        trail.stamp(Stage::MotionAccepted);
        self.stop(stop.request_id, trail)
    }

    fn stop(&mut self, id: u64, trail: LatencyTrail) -> Vec<Output> {
        let mut out = Vec::new();
        self.remember(id, trail);
        self.cancel_queued(
            FailureReason::Stopped,
            &format!("cancelled by stop {id}"),
            &mut out,
        );
        self.motion = self.motion.braked(None);
        self.pending_stops.push(id);
        self.stopped_by = Some(id);
        self.stops_sent += 1;
        out.push(Output::Control(Command::Stop));
        out
    }

    /// A plan came back from the planning thread.
    pub fn on_plan(&mut self, epoch: u64, result: Result<Motion, PlanFailure>) -> Vec<Output> {
        let mut out = Vec::new();
        let id = match &result {
            Ok(m) => m.request_id,
            Err(f) => f.request_id,
        };
        // Cancelled meanwhile (and already reported): drop it.
        if epoch != self.epoch || self.in_flight() != Some(id) {
            return out;
        }
        let Some(request) = self.next.take() else {
            return out;
        };
        match result {
            Ok(motion) => {
                let handed = Handed { request, epoch };
                self.motion = match self.motion {
                    ArmMotion::Braking {
                        cut,
                        preempting_for,
                        ..
                    } => ArmMotion::Braking {
                        cut,
                        start: Some(handed),
                        preempting_for,
                    },
                    _ => ArmMotion::Starting(handed),
                };
                out.push(Output::Control(Command::Start(motion)));
            }
            Err(f) => out.push(self.fail(id, f.reason, &f.detail)),
        }
        out
    }

    /// Plans the waiting request once the arm holds at rest with nothing handed on; preempts a
    /// plan that starts at a braking's end when a later request waits.
    fn plan_waiting(&mut self, out: &mut Vec<Output>) {
        if !self.next.waiting() || self.fault.is_some() || self.stopped_by.is_some() {
            return;
        }
        match self.motion {
            ArmMotion::Holding => {
                if let (Some(request), Some(from_q)) = (self.next.take(), self.hold_q) {
                    out.push(self.plan(request, from_q));
                }
            }
            ArmMotion::Starting(_) | ArmMotion::Running(_) => {
                // Planned before the later request came: it makes way as a running one would.
                let id = match self.next {
                    NextRequest::Waiting(r) => Some(r.request_id),
                    _ => None,
                };
                self.motion = self.motion.braked(id);
                out.push(Output::Control(Command::Preempt));
            }
            ArmMotion::Braking { .. } => {}
        }
    }

    /// An event of the control thread.
    pub fn on_event(&mut self, event: &Event) -> Vec<Output> {
        let mut out = Vec::new();
        match *event {
            Event::Started { request_id } => {
                self.motion = self.motion.started(request_id);
                let trail = self.trail_of(request_id);
                out.push(status(
                    request_id,
                    MotionState::Running,
                    FailureReason::None,
                    "started",
                    trail,
                ));
            }
            Event::Gripper {
                request_id,
                action,
                width_m,
                force_n,
            } => {
                if action == GripperAction::Grasp {
                    self.scene.closing(request_id);
                }
                self.next_gripper_id += 1;
                out.push(Output::Gripper(GripperCommand {
                    command_id: self.next_gripper_id,
                    width_m,
                    force_n,
                    epsilon_inner_m: crate::motion::grasp_epsilon_inner_m(width_m),
                    epsilon_outer_m: GRASP_EPSILON_M,
                    action: action as u8,
                    ..Default::default()
                }));
            }
            Event::GraspMissed {
                request_id,
                width_m,
                expected_m,
            } => {
                let detail = format!(
                    "grasp missed (fingers at {width_m:.4} m, expected {expected_m:.4} m); retreating"
                );
                let trail = self.trail_of(request_id);
                out.push(status(
                    request_id,
                    MotionState::Running,
                    FailureReason::GraspMissed,
                    &detail,
                    trail,
                ));
            }
            Event::Finished {
                request_id,
                outcome,
                at,
            } => {
                self.motion = self.motion.ended(request_id);
                self.hold_q = Some(at);
                self.scene.finished(request_id, &outcome, self.hand_grasped);
                if self.answered_by_io == Some(request_id) {
                    // Answered already, when this side latched its own fault.
                    self.answered_by_io = None;
                    return out;
                }
                let (state, reason, detail) = describe(&outcome);
                let trail = self.take_trail(request_id);
                out.push(status(request_id, state, reason, &detail, trail));
                self.plan_waiting(&mut out);
            }
            Event::Stopping { rest } => {
                // What the hand may hold now is in the scene the next plan is made in.
                if let Some(id) = self.motion.running() {
                    self.scene.cut_short(id, self.hand_grasped);
                }
                // A preemption (no operator stop pending): plan the next request from where the
                // arm comes to rest now, so it starts there without a pause.
                let preempting = matches!(
                    self.motion,
                    ArmMotion::Braking {
                        preempting_for: Some(_),
                        ..
                    }
                );
                if preempting
                    && self.pending_stops.is_empty()
                    && self.fault.is_none()
                    && self.next.waiting()
                    && let Some(request) = self.next.take()
                {
                    out.push(self.plan(request, rest));
                }
            }
            Event::Preempted { request_id } => {
                let preempting_for = match &mut self.motion {
                    ArmMotion::Braking { preempting_for, .. } => preempting_for.take(),
                    _ => None,
                };
                self.motion = self.motion.ended(request_id);
                self.scene.cut_short(request_id, self.hand_grasped);
                if self.answered_by_io == Some(request_id) {
                    self.answered_by_io = None;
                    return out;
                }
                let (reason, detail) = match (preempting_for, self.stopped_by) {
                    (_, Some(stop)) => (FailureReason::Stopped, format!("stopped by stop {stop}")),
                    (Some(by), None) => (
                        FailureReason::Preempted,
                        format!("superseded by request {by}"),
                    ),
                    (None, None) => (FailureReason::Preempted, "stopped".to_owned()),
                };
                out.push(self.fail(request_id, reason, &detail));
            }
            Event::Stopped {
                stop_s,
                at,
                settled,
            } => {
                self.motion = self.motion.at_rest();
                self.hold_q = Some(at);
                let ms = stop_s * 1e3;
                let (state, reason, detail) = if settled {
                    (
                        MotionState::Done,
                        FailureReason::None,
                        format!("at rest after {ms:.1} ms"),
                    )
                } else {
                    (
                        MotionState::Failed,
                        FailureReason::ControllerFault,
                        format!(
                            "the setpoint is at rest but the arm still moved {ms:.1} ms after the stop"
                        ),
                    )
                };
                for id in std::mem::take(&mut self.pending_stops) {
                    let trail = self.take_trail(id);
                    out.push(status(id, state, reason, &detail, trail));
                }
                self.plan_waiting(&mut out);
            }
            Event::Refused {
                request_id,
                why: why @ Refusal::RecoveryImpossible { .. },
            } => {
                let detail = refusal_detail(why);
                for id in self.answered_recoveries(request_id) {
                    out.push(self.fail(id, FailureReason::ControllerFault, &detail));
                }
            }
            Event::Refused {
                request_id,
                why: Refusal::Stopped,
            } if self.pending_recoveries.contains(&request_id) => {
                // A recovery pending when the operator stopped: cancelled with it.
                let detail = match self.stopped_by {
                    Some(stop) => format!("cancelled by stop {stop}: recover again"),
                    None => "cancelled by a stop: recover again".to_owned(),
                };
                for id in self.answered_recoveries(request_id) {
                    out.push(self.fail(id, FailureReason::Stopped, &detail));
                }
            }
            Event::Refused {
                request_id,
                why: why @ Refusal::InFault(_),
            } if self.pending_recoveries.contains(&request_id) => {
                // A new fault while it waited: it recovers nothing of what holds the arm now.
                let detail = format!("a new fault while recovering: {}", refusal_detail(why));
                for id in self.answered_recoveries(request_id) {
                    out.push(self.fail(id, FailureReason::ControllerFault, &detail));
                }
            }
            Event::Refused { request_id, why } => {
                let starting = match self.motion {
                    ArmMotion::Starting(h) => Some(h),
                    _ => None,
                };
                self.motion = self.motion.ended(request_id);
                match (why, starting, self.hold_q) {
                    (
                        Refusal::StartMismatch { .. },
                        Some(Handed { request, epoch }),
                        Some(from_q),
                    ) if request.request_id == request_id
                        && self.replanned != Some(request_id)
                        && epoch == self.epoch
                        && !self.next.waiting() =>
                    {
                        // The held configuration moved between planning and starting: plan again,
                        // once, from where the arm is held now.
                        self.replanned = Some(request_id);
                        out.push(self.plan(request, from_q));
                    }
                    (other, _, _) => {
                        let reason = match other {
                            Refusal::InFault(_) => FailureReason::ControllerFault,
                            Refusal::Stopped => FailureReason::Stopped,
                            _ => FailureReason::Rejected,
                        };
                        if other == Refusal::StaleRecovery {
                            self.pending_recoveries.retain(|r| *r != request_id);
                        }
                        out.push(self.fail(request_id, reason, &refusal_detail(other)));
                    }
                }
            }
            Event::Faulted {
                fault,
                aborted,
                raised,
            } => {
                self.faults_seen = self.faults_seen.max(raised);
                self.fault = Some(fault);
                for id in [self.motion.running(), aborted].into_iter().flatten() {
                    self.motion = self.motion.ended(id);
                }
                if let Some(id) = aborted {
                    self.scene.cut_short(id, self.hand_grasped);
                }
                let detail = format!("controller fault: {fault}");
                if let Some(id) = aborted.filter(|id| self.answered_by_io.take() != Some(*id)) {
                    out.push(self.fail(id, FailureReason::ControllerFault, &detail));
                }
                self.cancel_queued(FailureReason::ControllerFault, &detail, &mut out);
            }
            Event::RecoverArm { .. } => {
                self.next_recovery_id += 1;
                out.push(Output::RecoverArm(ArmRecovery {
                    command_id: self.next_recovery_id,
                    stamp_ns: monotonic_now_ns(),
                }));
            }
            Event::Recovered { request_id, at } => {
                self.fault = None;
                self.hold_q = Some(at);
                for id in self.answered_recoveries(request_id) {
                    let trail = self.take_trail(id);
                    let done = "recovered; holding";
                    out.push(status(
                        id,
                        MotionState::Done,
                        FailureReason::None,
                        done,
                        trail,
                    ));
                }
            }
            Event::Resumed { request_id, .. } => {
                // Every resume asked up to this one is answered by it.
                let k = self
                    .pending_resumes
                    .iter()
                    .position(|&(r, _)| r == request_id)
                    .map_or(0, |k| k + 1);
                let answered: Vec<_> = self.pending_resumes.drain(..k).collect();
                // A stop sent after the resume holds again (the control thread latched it after
                // the resume); the held configuration is the stop's rest, known from Stopped.
                let overtaken = answered.last().is_some_and(|&(_, s)| s != self.stops_sent);
                let done = match (overtaken, self.stopped_by) {
                    (true, Some(stop)) => format!("resumed, then stopped again by stop {stop}"),
                    _ => {
                        self.stopped_by = None;
                        "resumed: motions are accepted again".to_owned()
                    }
                };
                for (id, _) in answered {
                    let trail = self.take_trail(id);
                    out.push(status(
                        id,
                        MotionState::Done,
                        FailureReason::None,
                        &done,
                        trail,
                    ));
                }
                out.push(Output::PublishState);
            }
            Event::ModeChanged { .. } => out.push(Output::PublishState),
            // Telling the arm of a load is the control thread's; here it is only recorded.
            Event::LoadIdentified {
                request_id,
                mass_kg,
                residual_nm,
                held,
                ..
            } => self.loads.push(IdentifiedLoad {
                request_id,
                mass_kg,
                residual_nm,
                held,
            }),
            Event::LoadReleased { .. } => {}
        }
        out
    }

    /// A fault found on this side (the control thread stalled, a call to the robot past its
    /// deadline): latched here at once, so every motion is refused and the running one is
    /// answered even while the control thread cannot hear; handed to the control thread, which
    /// latches it when it runs again. The fault shown is the first one latched.
    pub fn on_io_fault(&mut self, fault: FaultRecord) -> Vec<Output> {
        let mut out = Vec::new();
        if self.fault.is_none() {
            self.fault = Some(fault);
            let detail = format!("controller fault: {fault}");
            if let Some(id) = self.motion.running() {
                self.motion = self.motion.ended(id);
                self.answered_by_io = Some(id);
                out.push(self.fail(id, FailureReason::ControllerFault, &detail));
            }
            self.cancel_queued(FailureReason::ControllerFault, &detail, &mut out);
            out.push(Output::PublishState);
        }
        out.push(Output::Control(Command::Fault(fault)));
        out
    }

    /// The fault latched on this side, if any (the control thread's, once it has reported one).
    pub fn fault(&self) -> Option<FaultRecord> {
        self.fault
    }

    /// A snapshot of the control thread: the held configuration while holding at rest.
    pub fn on_snapshot(&mut self, snapshot: &Snapshot) {
        self.hand_grasped = snapshot.grasped;
        self.scene.watch_hand(snapshot);
        if snapshot.mode == ControllerMode::Holding
            && snapshot.at_rest
            && !matches!(
                self.motion,
                ArmMotion::Running(_) | ArmMotion::Braking { .. }
            )
            && self.hold_q.is_none()
        {
            self.hold_q = Some(snapshot.q_desired);
        }
    }
}

#[cfg(test)]
mod tests;
