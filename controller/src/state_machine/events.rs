//! What goes into the controller's state machine (commands from the non-real-time side) and
//! what comes out of it (events, faults). Everything but [`Command::Start`] is `Copy` and small,
//! so it crosses the preallocated queues between the threads without allocating.

use crate::motion::Task;
use crate::robot_call::RobotCall;
use robot_model::DOF;
use shm_types::{ControllerMode, FaultCode, GripperAction, LatencyTrail, Rejection};

/// A planned motion ready to run.
#[derive(Debug, Clone)]
pub struct Motion {
    /// The request it answers.
    pub request_id: u64,
    /// The plan; it starts at rest at the configuration it was planned from.
    pub task: Task,
    /// The request's pipeline stamps.
    pub trail: LatencyTrail,
}

/// A request to the state machine.
#[derive(Debug)]
pub enum Command {
    /// Run `motion`; accepted only while holding at the configuration it starts from.
    Start(Motion),
    /// An operator's stop: cancel the running motion, the motion queued behind a preemption
    /// and a pending recovery, decelerate to rest and stay there: every [`Command::Start`] is
    /// refused ([`Refusal::Stopped`]) until [`Command::Resume`]. (Which requests asked for it is
    /// the non-real-time side's bookkeeping: every stop pending at [`Event::Stopped`] is done.)
    Stop,
    /// Make way for the next request: cancel the running motion and decelerate to rest, where a
    /// motion planned from that rest may be started at once. Latches nothing.
    Preempt,
    /// Leave an operator's stop: motions are accepted again. Answered by [`Event::Resumed`].
    Resume {
        /// The resume request.
        request_id: u64,
    },
    /// A fault the other thread found (the control thread stalled, the robot not answering a
    /// call): latched like any other, the arm left to the robot (it was not commanded).
    Fault(FaultRecord),
    /// Leave a latched fault: the one counted `faults_seen`-th, as the asker knew it (a newer
    /// fault is not cleared by an older request).
    Recover {
        /// The recovery request.
        request_id: u64,
        /// Faults raised before the request was made, as far as the asker knew.
        faults_seen: u64,
        /// When the request arrived, CLOCK_MONOTONIC ns: its time-out runs from then, however
        /// long the control thread was kept from hearing it.
        asked_ns: u64,
    },
}

/// Why a fault was raised, with the numbers that tripped it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaultRecord {
    /// What went wrong.
    pub code: FaultCode,
    /// Joint concerned, 1-based; 0 when none.
    pub joint: u8,
    /// The measured quantity (rad, Nm, ms or states, by `code`).
    pub value: f64,
    /// The bound it crossed, same unit.
    pub limit: f64,
    /// The arm's error flags at the time.
    pub arm_flags: u32,
    /// The validation failure, for [`FaultCode::InvalidState`].
    pub rejection: Option<Rejection>,
    /// The call to the robot or the hand that got no answer, for
    /// [`FaultCode::RobotNotAnswering`].
    pub call: Option<RobotCall>,
}

impl FaultRecord {
    /// A fault with no joint and no numbers.
    pub fn plain(code: FaultCode) -> Self {
        Self {
            code,
            joint: 0,
            value: 0.0,
            limit: 0.0,
            arm_flags: 0,
            rejection: None,
            call: None,
        }
    }
}

impl core::fmt::Display for FaultRecord {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let j = self.joint;
        match self.code {
            FaultCode::None => write!(f, "no fault"),
            FaultCode::ArmReflex => write!(
                f,
                "the arm raised a reflex: {} (flags {:#x})",
                shm_types::error_flags::Names(self.arm_flags),
                self.arm_flags
            ),
            FaultCode::ArmRestarted => write!(
                f,
                "the arm's state sequence went back from {} to {}: the arm restarted",
                self.limit, self.value
            ),
            FaultCode::StateGap => write!(
                f,
                "{} arm states were lost in a row (the robot tolerates {})",
                self.value, self.limit
            ),
            FaultCode::ArmLost => write!(
                f,
                "no arm state for {:.1} ms (limit {} ms): the arm is lost",
                self.value, self.limit
            ),
            FaultCode::InvalidState => match &self.rejection {
                Some(r) => write!(f, "the arm sent an invalid state: {r}"),
                None => write!(f, "the arm sent an invalid state"),
            },
            FaultCode::BadCommand => write!(
                f,
                "joint {j}: the commanded torque {} Nm is not finite or beyond {} Nm",
                self.value, self.limit
            ),
            FaultCode::FollowingError => write!(
                f,
                "joint {j} lagged {:.4} rad behind its setpoint (limit {} rad)",
                self.value, self.limit
            ),
            FaultCode::ExternalTorque => write!(
                f,
                "joint {j}: external torque {:.2} Nm beyond {} Nm (collision)",
                self.value, self.limit
            ),
            FaultCode::CommandLoss => write!(
                f,
                "the robot received {:.2} of the last 100 commands in time (minimum {}): the \
                 controller is starved (a real-time kernel and priority keep it on time)",
                self.value, self.limit
            ),
            FaultCode::ControlThreadStalled => write!(
                f,
                "the control thread reported nothing for {:.1} ms (limit {} ms): it hangs; the \
                 robot's connection was dropped",
                self.value, self.limit
            ),
            FaultCode::RobotNotAnswering => write!(
                f,
                "robot_not_answering: {}: no answer within {:.0} ms; the connection was dropped",
                self.call.map_or("a call", RobotCall::name),
                self.limit
            ),
        }
    }
}

/// How a motion ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outcome {
    /// At its goal, settled.
    Done,
    /// The plan ended but the arm did not settle at the goal in time.
    NotReached {
        /// Joint with the largest error, 1-based.
        joint: u8,
        /// Its error, rad.
        error_rad: f64,
    },
    /// The gripper closed on nothing (or on something of another width); the arm retreated.
    GraspMissed {
        /// Where the fingers stopped, m.
        width_m: f64,
        /// The object width asked for, m.
        expected_m: f64,
        /// Whether the gripper reported holding something.
        grasped: bool,
    },
    /// The fingers did not open far enough for the approach in time.
    GripperNotOpen {
        /// Finger distance, m.
        width_m: f64,
        /// Distance needed, m.
        needed_m: f64,
    },
    /// The arm did not take the new load in the hand in time (over FCI: the robot did not
    /// come to rest, or stayed out of reach); the arm holds where the plan stopped.
    LoadNotTaken {
        /// The load's mass, kg (0: the load dropped).
        mass_kg: f64,
    },
    /// The empty hand could not be weighed still at the pre-grasp in [`super::TARE_ATTEMPTS`]
    /// tries; the arm holds there, before the approach.
    TareUnclear {
        /// The fastest joint velocity in the last try, rad/s.
        fastest_rad_per_s: f64,
    },
    /// Weighing the object after the lift gave no load the arm may carry (the arm moved, the
    /// hand touches something, more than the rated payload, a pull upwards); the arm holds
    /// where it weighed.
    LoadUnclear {
        /// The estimated mass, kg.
        mass_kg: f64,
        /// The largest joint torque a point mass at the TCP does not explain, Nm.
        residual_nm: f64,
        /// The fastest joint velocity while the hand was weighed, empty or holding, rad/s.
        fastest_rad_per_s: f64,
    },
}

/// Why a command was not taken.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Refusal {
    /// The controller is in a fault; only a recovery is accepted.
    InFault(FaultCode),
    /// Another motion is running or stopping; stop first.
    Busy,
    /// No arm state yet.
    NoArm,
    /// A recovery asked before the latest fault was raised.
    StaleRecovery,
    /// An operator's stop is in force (a motion waits for a resume), or cancelled this
    /// recovery.
    Stopped,
    /// The arm cannot carry out the recovery now (its user stop is pressed, say): the fault
    /// stays latched until a recovery asked for once it can.
    RecoveryImpossible {
        /// Why, in words for whoever asked.
        why: &'static str,
    },
    /// The plan starts elsewhere than the configuration held now.
    StartMismatch {
        /// Joint with the largest difference, 1-based.
        joint: u8,
        /// The difference, rad.
        by_rad: f64,
    },
}

/// Something the non-real-time side must publish, log or act on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event {
    /// A motion's first sample was commanded.
    Started {
        /// The request.
        request_id: u64,
    },
    /// Command the gripper.
    Gripper {
        /// The request.
        request_id: u64,
        /// Move (open) or grasp.
        action: GripperAction,
        /// Target finger distance, m.
        width_m: f64,
        /// Grasp force, N.
        force_n: f64,
    },
    /// The grasp check failed; the motion goes on to retreat and will end as a miss.
    GraspMissed {
        /// The request.
        request_id: u64,
        /// Finger distance, m.
        width_m: f64,
        /// Object width asked for, m.
        expected_m: f64,
    },
    /// The load in the hand was identified after the lift.
    LoadIdentified {
        /// The request.
        request_id: u64,
        /// Its mass, kg.
        mass_kg: f64,
        /// The largest joint torque a point mass at the TCP does not explain, Nm.
        residual_nm: f64,
        /// The fastest joint velocity while the hand was weighed, empty or holding, rad/s.
        fastest_rad_per_s: f64,
        /// Whether it is held as a load from now on (false: lighter than noise, or not clean).
        held: bool,
    },
    /// The hand holds nothing any more (opened, or the object slipped out): its load is dropped.
    LoadReleased {
        /// The request.
        request_id: u64,
        /// Its mass, kg.
        mass_kg: f64,
    },
    /// A motion ended; the controller holds `at`.
    Finished {
        /// The request.
        request_id: u64,
        /// How.
        outcome: Outcome,
        /// The configuration held now, rad.
        at: [f64; DOF],
    },
    /// A stop began; the setpoint comes to rest at `rest` (a motion planned from there may be
    /// queued to start the moment it does).
    Stopping {
        /// Where the setpoint comes to rest, rad.
        rest: [f64; DOF],
    },
    /// A running motion was cancelled by a stop.
    Preempted {
        /// The request.
        request_id: u64,
    },
    /// The stops asked for so far are done: the desired state is at rest.
    Stopped {
        /// Robot time from the (first) stop command to rest, s.
        stop_s: f64,
        /// The configuration held now, rad.
        at: [f64; DOF],
        /// Whether the arm itself came to rest (false: it still moved when the controller gave
        /// up waiting, a second after the stop profile ended).
        settled: bool,
    },
    /// A command was refused.
    Refused {
        /// The request.
        request_id: u64,
        /// Why.
        why: Refusal,
    },
    /// The controller faulted; `aborted` is the motion it was running.
    Faulted {
        /// What happened.
        fault: FaultRecord,
        /// The motion cut short, if any.
        aborted: Option<u64>,
        /// Faults raised since start, this one included (what a recovery must have seen).
        raised: u64,
    },
    /// Ask the arm to clear its latched reflex.
    RecoverArm {
        /// The recovery request.
        request_id: u64,
    },
    /// The fault is cleared (or there was none); the controller holds `at`.
    Recovered {
        /// The recovery request.
        request_id: u64,
        /// The configuration held now, rad (the measured one after a fault).
        at: [f64; DOF],
    },
    /// An operator's stop no longer holds (or none did): motions are accepted again from `at`.
    Resumed {
        /// The resume request.
        request_id: u64,
        /// The configuration held now, rad.
        at: [f64; DOF],
    },
    /// The mode changed.
    ModeChanged {
        /// The new mode.
        mode: ControllerMode,
    },
}

/// The events of one call, inline (a call raises only a handful).
pub type Events = heapless::Vec<Event, 16>;

/// What the non-real-time side shows of the state machine.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Snapshot {
    /// Mode.
    pub mode: ControllerMode,
    /// The latched fault, if any.
    pub fault: Option<FaultRecord>,
    /// Whether an operator's stop is in force (until a resume; also under a fault).
    pub stopped: bool,
    /// When the control thread took this snapshot, CLOCK_MONOTONIC ns (0 from the state
    /// machine itself: the control thread stamps it).
    pub taken_ns: u64,
    /// The running or stopping request, 0 when none.
    pub request_id: u64,
    /// Newest arm state's sequence number.
    pub arm_seq: u64,
    /// Measured joint positions, rad.
    pub q: [f64; DOF],
    /// Desired joint positions, rad.
    pub q_desired: [f64; DOF],
    /// Whether the desired state is at rest (holding, or idle).
    pub at_rest: bool,
    /// Gripper finger distance, m.
    pub gripper_width_m: f64,
    /// Whether the gripper holds an object.
    pub grasped: bool,
    /// The arm's error flags.
    pub arm_flags: u32,
    /// States lost in tolerated gaps.
    pub lost_states: u64,
    /// States rejected by validation (filled in by the control thread, which owns the gate).
    pub rejected_states: u64,
}

impl Snapshot {
    /// What is shown of a control thread never heard from: idle, no arm, taken at time 0.
    pub fn unheard() -> Self {
        Self {
            mode: ControllerMode::Idle,
            fault: None,
            stopped: false,
            taken_ns: 0,
            request_id: 0,
            arm_seq: 0,
            q: [0.0; DOF],
            q_desired: [0.0; DOF],
            at_rest: true,
            gripper_width_m: 0.0,
            grasped: false,
            arm_flags: 0,
            lost_states: 0,
            rejected_states: 0,
        }
    }
}
