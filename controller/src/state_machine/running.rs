//! Executing one motion: stepping through its segments at the arm's pace, firing each
//! segment's gripper action once, waiting where a segment waits (for the fingers, or for the
//! arm to take a new load), and deciding how it ended.

use super::events::{Event, Events, Motion, Outcome};
use super::held_load::{HeldLoad, LOAD_TAKE_TIMEOUT_S, Weighing, WeighingWindow};
use crate::motion::{GripperMove, JointSample, Segment, WeighedHand};
use robot_model::{ArmDynamics, DOF};
use shm_types::{ArmState, GripperAction};

/// How close every joint must come to the goal for a motion to count as finished, rad: at the
/// Panda's reach a few millimetres at the TCP, so "done" pointing means there, while the static
/// sag of joint impedance under an unmodelled load of a few hundred grams still counts as
/// there. Joint 7 turns the hand about the TCP without moving it; its stiffness is a twelfth of
/// the shoulder's, so the real joint's stiction (about 0.3 Nm) alone can hold it 6 mrad short.
pub const SETTLE_TOLERANCE_RAD: [f64; DOF] = [0.003, 0.003, 0.003, 0.003, 0.003, 0.003, 0.01];

/// Settle tolerance per joint at the end of a grasp, rad: the arm carries an object whose
/// weight the impedance law does not know, so it sags by torque / stiffness; a transport needs
/// no pointing accuracy.
pub const SETTLE_TOLERANCE_CARRYING_RAD: [f64; DOF] = [0.02; DOF];
/// How slow every joint must be for a motion to count as finished, rad/s.
pub const SETTLE_VELOCITY_RAD_PER_S: f64 = 0.02;
/// How long after the plan ends the arm may take to settle, s.
pub const SETTLE_TIMEOUT_S: f64 = 2.0;
/// How far under the needed width the fingers may read and still count as open, m.
pub const OPEN_TOLERANCE_M: f64 = 5e-4;
/// How long the approach waits for the fingers to open, s.
pub const OPEN_TIMEOUT_S: f64 = 3.0;

/// Weighings of the empty hand before a grasp gives up on the arm coming to rest.
pub const TARE_ATTEMPTS: u32 = 3;

/// The fingers count as moving while their measured width changed by more than this, m, ...
pub const FINGER_MOTION_M: f64 = 2e-4;
/// ... within this much robot time, s (a Franka Hand reports its width at about 60 Hz).
pub const FINGERS_STILL_S: f64 = 0.05;

/// What follows the end of a weighing.
enum WeighEnd {
    /// The next segment.
    Next,
    /// The same weighing once more (the arm was not still).
    Again,
    /// The motion ends here.
    Stop(Outcome),
}

/// A motion being executed.
#[derive(Debug)]
pub(crate) struct Running {
    pub(crate) motion: Motion,
    segment: usize,
    /// Time into the current segment, s.
    t_s: f64,
    entered: bool,
    waited_s: f64,
    settle_s: f64,
    missed: Option<Outcome>,
    /// The fingers are opening or closing for this motion (not holding, not done).
    fingers_moving: bool,
    /// Per-joint settle tolerance at the end, rad: looser for a grasp, whose end carries the
    /// object (decided once, from the plan).
    settle_tolerance_rad: &'static [f64; DOF],
    /// The weighing under way, of a [`Segment::Weigh`].
    window: WeighingWindow,
    /// The mean torques with the hand empty, Nm, once weighed still.
    tare_nm: Option<[f64; DOF]>,
    /// The fastest joint velocity while the empty hand was weighed, rad/s.
    tare_fastest_rad_per_s: f64,
    /// Weighings of the empty hand so far.
    tare_attempts: u32,
    /// How long the plan has waited for the arm to take a new load, s.
    load_wait_s: f64,
    /// The finger width last seen to change, m.
    finger_width_m: f64,
    /// Robot time since the fingers' width last changed, s.
    fingers_still_s: f64,
}

/// What a running motion reads and changes beside the arm's state.
pub(crate) struct Context<'a> {
    /// The arm's model (to identify a load).
    pub(crate) model: &'a ArmDynamics,
    /// What the hand holds.
    pub(crate) load: &'a mut HeldLoad,
}

fn at_rest(q: [f64; DOF]) -> JointSample {
    JointSample {
        q,
        dq: [0.0; DOF],
        ddq: [0.0; DOF],
    }
}

impl Running {
    pub(crate) fn new(motion: Motion) -> Self {
        let carrying = motion
            .task
            .segments()
            .iter()
            .any(|s| matches!(s, Segment::CheckGrasp { .. }));
        Self {
            settle_tolerance_rad: if carrying {
                &SETTLE_TOLERANCE_CARRYING_RAD
            } else {
                &SETTLE_TOLERANCE_RAD
            },
            motion,
            segment: 0,
            t_s: 0.0,
            entered: false,
            waited_s: 0.0,
            settle_s: 0.0,
            missed: None,
            fingers_moving: false,
            window: WeighingWindow::default(),
            tare_nm: None,
            tare_fastest_rad_per_s: 0.0,
            tare_attempts: 0,
            load_wait_s: 0.0,
            finger_width_m: f64::NAN,
            fingers_still_s: f64::INFINITY,
        }
    }

    pub(crate) fn request_id(&self) -> u64 {
        self.motion.request_id
    }

    /// Whether the fingers are closing on the object, seen moving (their width changed within
    /// [`FINGERS_STILL_S`]): the hand then pushes on the object and feels its reaction. Once
    /// they stop, and while the grasp is checked, a push is a push.
    pub(crate) fn closing_on_object(&self) -> bool {
        let closing = matches!(
            self.motion.task.segments().get(self.segment),
            Some(Segment::Gripper {
                command: GripperMove::Grasp { .. },
                ..
            })
        );
        closing && self.fingers_still_s < FINGERS_STILL_S
    }

    /// Follows the measured finger width over `dt_s` of robot time.
    fn watch_fingers(&mut self, dt_s: f64, width_m: f64) {
        if (width_m - self.finger_width_m).abs() > FINGER_MOTION_M {
            self.finger_width_m = width_m;
            self.fingers_still_s = 0.0;
        } else if self.finger_width_m.is_nan() {
            self.finger_width_m = width_m;
        } else {
            self.fingers_still_s += dt_s;
        }
    }

    /// Whether the fingers are still opening or closing for this motion: a stop then stops them
    /// too. Once a grasp has been checked (or the opening awaited) they are left alone, so an
    /// object held is never released by a stop.
    pub(crate) fn fingers_moving(&self) -> bool {
        self.fingers_moving
    }

    /// Advances `dt_s` of robot time with the arm in `arm`: the desired state now, and the
    /// outcome once the motion has ended. Allocation-free.
    pub(crate) fn advance(
        &mut self,
        dt_s: f64,
        arm: &ArmState,
        mut cx: Context<'_>,
        events: &mut Events,
    ) -> (JointSample, Option<Outcome>) {
        self.watch_fingers(dt_s, arm.gripper_width_m);
        let mut remaining = dt_s;
        loop {
            let Some(segment) = self.motion.task.segments().get(self.segment) else {
                return self.settle(remaining, arm);
            };
            if !self.entered {
                // Every segment starts at rest: where an arm that compensates loads is told
                // of a new one before it moves on.
                if let Some(change) = cx.load.pending() {
                    self.load_wait_s += remaining;
                    let outcome =
                        (self.load_wait_s > LOAD_TAKE_TIMEOUT_S).then_some(Outcome::LoadNotTaken {
                            mass_kg: change.load.map_or(0.0, |p| p.mass),
                        });
                    return (at_rest(segment.start()), outcome);
                }
                self.load_wait_s = 0.0;
                self.entered = true;
                match segment {
                    Segment::Gripper { .. } => self.fingers_moving = true,
                    Segment::CheckGrasp { .. } => self.fingers_moving = false,
                    _ => {}
                }
                if let Some(missed) = enter(segment, self.motion.request_id, arm, events) {
                    self.missed = Some(missed);
                }
                self.window = WeighingWindow::default();
            }
            if let Segment::AwaitOpen { q, min_width_m } = segment {
                // A hand's widest opening may read a hair under the nominal 0.08 m.
                let open = arm.gripper_width_m >= *min_width_m - OPEN_TOLERANCE_M;
                if open {
                    self.fingers_moving = false;
                }
                if !open {
                    self.waited_s += remaining;
                    let outcome =
                        (self.waited_s > OPEN_TIMEOUT_S).then_some(Outcome::GripperNotOpen {
                            width_m: arm.gripper_width_m,
                            needed_m: *min_width_m,
                        });
                    return (at_rest(*q), outcome);
                }
            } else {
                let d = segment.duration_s();
                if let Segment::Weigh { settle_s, .. } = segment
                    && self.t_s + remaining >= *settle_s
                {
                    self.window.add(&arm.tau_measured, &arm.q, &arm.dq);
                }
                if self.t_s + remaining < d {
                    self.t_s += remaining;
                    return (segment.sample(self.t_s), None);
                }
                remaining -= d - self.t_s;
                if let Segment::Weigh { q, hand, .. } = *segment {
                    match self.weigh(hand, arm, &mut cx, events) {
                        WeighEnd::Next => {}
                        WeighEnd::Again => {
                            self.t_s = 0.0;
                            return (at_rest(q), None);
                        }
                        WeighEnd::Stop(unclear) => return (at_rest(q), Some(unclear)),
                    }
                }
            }
            self.segment += 1;
            self.t_s = 0.0;
            self.entered = false;
        }
    }

    /// The end of a [`Segment::Weigh`]: the empty hand's torques are the tare; the object's,
    /// beyond the tare, are its load, held from now on. Nothing is weighed after a missed grasp
    /// (the fingers were opened) or once the hand holds nothing. A weighing that is not clean
    /// ends the motion where it stands.
    fn weigh(
        &mut self,
        hand: WeighedHand,
        arm: &ArmState,
        cx: &mut Context<'_>,
        events: &mut Events,
    ) -> WeighEnd {
        let window = core::mem::take(&mut self.window);
        if hand == WeighedHand::Empty {
            self.tare_attempts += 1;
            self.tare_nm = window.still().then(|| window.mean_tau()).flatten();
            self.tare_fastest_rad_per_s = window.fastest_rad_per_s();
            return match self.tare_nm {
                Some(_) => WeighEnd::Next,
                // Found before the approach, not after the lift with the object in the hand.
                None if self.tare_attempts < TARE_ATTEMPTS => WeighEnd::Again,
                None => WeighEnd::Stop(Outcome::TareUnclear {
                    fastest_rad_per_s: self.tare_fastest_rad_per_s,
                }),
            };
        }
        if self.missed.is_some() || arm.grasped == 0 {
            return WeighEnd::Next;
        }
        let Some(estimate) = window.estimate(cx.model, &self.tare_nm.unwrap_or([0.0; DOF])) else {
            return WeighEnd::Next;
        };
        // A hand that is not heard may hold the object or not: no load can be said.
        let heard = arm.grasped == 1;
        let weighing = if heard {
            estimate.weighing(window.still() && self.tare_nm.is_some())
        } else {
            Weighing::Unclear
        };
        let fastest_rad_per_s = window.fastest_rad_per_s().max(self.tare_fastest_rad_per_s);
        let _ = events.push(Event::LoadIdentified {
            request_id: self.motion.request_id,
            mass_kg: estimate.mass_kg,
            residual_nm: estimate.residual_nm,
            fastest_rad_per_s,
            held: matches!(weighing, Weighing::Load(Some(_))),
        });
        match weighing {
            Weighing::Load(load) => {
                cx.load.hold(load, arm.gripper_width_m);
                WeighEnd::Next
            }
            Weighing::Unclear => WeighEnd::Stop(Outcome::LoadUnclear {
                mass_kg: estimate.mass_kg,
                residual_nm: estimate.residual_nm,
                fastest_rad_per_s,
            }),
        }
    }

    /// After the last segment: hold the goal until the arm has settled there, or time out.
    fn settle(&mut self, dt_s: f64, arm: &ArmState) -> (JointSample, Option<Outcome>) {
        let goal = self.motion.task.goal();
        self.settle_s += dt_s;
        let tolerance = self.settle_tolerance_rad;
        // The joint furthest outside its tolerance (as a fraction of it), and its error.
        let (joint, error_rad) =
            (0..DOF)
                .map(|i| (i, (arm.q[i] - goal[i]).abs()))
                .fold((0, 0.0), |best, e| {
                    if e.1 / tolerance[e.0] > best.1 / tolerance[best.0] {
                        e
                    } else {
                        best
                    }
                });
        // There and still: an arm swinging through the goal is not done yet.
        let still = arm.dq.iter().all(|v| v.abs() <= SETTLE_VELOCITY_RAD_PER_S);
        let outcome = if error_rad <= tolerance[joint] && still {
            Some(self.missed.unwrap_or(Outcome::Done))
        } else if self.settle_s > SETTLE_TIMEOUT_S {
            Some(Outcome::NotReached {
                joint: joint as u8 + 1,
                error_rad,
            })
        } else {
            None
        };
        (at_rest(goal), outcome)
    }
}

/// Fires `segment`'s action on entering it; returns the miss when it is a failed grasp check.
fn enter(
    segment: &Segment,
    request_id: u64,
    arm: &ArmState,
    events: &mut Events,
) -> Option<Outcome> {
    let open = shm_types::motion::MAX_GRIPPER_WIDTH_M;
    match segment {
        Segment::Gripper { command, .. } => {
            let (action, width_m, force_n) = match *command {
                GripperMove::Open => (GripperAction::Move, open, 0.0),
                GripperMove::Grasp { width_m, force_n } => (GripperAction::Grasp, width_m, force_n),
            };
            let _ = events.push(Event::Gripper {
                request_id,
                action,
                width_m,
                force_n,
            });
            None
        }
        Segment::CheckGrasp {
            width_m,
            epsilon_inner_m,
            epsilon_outer_m,
            ..
        } => {
            let w = arm.gripper_width_m;
            let grasped = arm.grasped == 1;
            if grasped && w > width_m - epsilon_inner_m && w < width_m + epsilon_outer_m {
                return None;
            }
            let _ = events.push(Event::GraspMissed {
                request_id,
                width_m: w,
                expected_m: *width_m,
            });
            // Let go of whatever the fingers hold, then retreat as planned.
            let _ = events.push(Event::Gripper {
                request_id,
                action: GripperAction::Move,
                width_m: open,
                force_n: 0.0,
            });
            Some(Outcome::GraspMissed {
                width_m: w,
                expected_m: *width_m,
                grasped,
            })
        }
        Segment::Joint(_)
        | Segment::Line(_)
        | Segment::AwaitOpen { .. }
        | Segment::Weigh { .. } => None,
    }
}
