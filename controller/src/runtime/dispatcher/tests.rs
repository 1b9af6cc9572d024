//! The dispatcher's rules, one test a rule.
use super::*;
use crate::motion::Task;
use robot_model::PANDA;

fn request(request_id: u64, kind: MotionKind) -> MotionRequest {
    MotionRequest {
        request_id,
        kind: kind as u8,
        ..Default::default()
    }
}

fn holding() -> Dispatcher {
    let mut d = Dispatcher::new();
    d.on_event(&Event::Recovered {
        request_id: 0,
        at: PANDA.ready_q_rad,
    });
    d
}

fn motion(request_id: u64) -> Motion {
    Motion {
        request_id,
        task: Task::new(vec![]),
        trail: LatencyTrail::default(),
    }
}

fn statuses(out: &[Output]) -> Vec<(u64, Option<MotionState>, Option<FailureReason>)> {
    out.iter()
        .filter_map(|o| match o {
            Output::Status(s) => Some((s.request_id, s.state().ok(), s.reason().ok())),
            _ => None,
        })
        .collect()
}

#[test]
fn a_stop_cancels_the_plan_in_flight_and_its_late_result_is_dropped() {
    let mut d = holding();
    let out = d.on_request(&request(1, MotionKind::GoHome));
    let Some(Output::Plan { epoch, .. }) = out.first() else {
        panic!("{out:?}")
    };
    let epoch = *epoch;
    let out = d.on_stop(&StopRequest {
        request_id: 2,
        ..Default::default()
    });
    assert_eq!(
        statuses(&out),
        [(1, Some(MotionState::Failed), Some(FailureReason::Stopped))]
    );
    assert!(matches!(out.last(), Some(Output::Control(Command::Stop))));
    // The plan comes back from the cancelled epoch: never started.
    assert!(d.on_plan(epoch, Ok(motion(1))).is_empty());
    let out = d.on_event(&Event::Stopped {
        stop_s: 0.0,
        at: PANDA.ready_q_rad,
        settled: true,
    });
    assert_eq!(
        statuses(&out),
        [(2, Some(MotionState::Done), Some(FailureReason::None))]
    );
}

#[test]
fn a_request_during_a_motion_stops_it_and_is_planned_from_the_rest() {
    let mut d = holding();
    d.on_request(&request(1, MotionKind::GoHome));
    d.on_plan(d.epoch(), Ok(motion(1)));
    d.on_event(&Event::Started { request_id: 1 });
    let out = d.on_request(&request(3, MotionKind::GoHome));
    assert!(
        matches!(out.as_slice(), [Output::Control(Command::Preempt)]),
        "{out:?}"
    );
    let out = d.on_event(&Event::Preempted { request_id: 1 });
    assert_eq!(
        statuses(&out),
        [(1, Some(MotionState::Failed), Some(FailureReason::Preempted))]
    );
    let mut rest = PANDA.ready_q_rad;
    rest[0] = 0.2;
    let out = d.on_event(&Event::Stopped {
        stop_s: 0.1,
        at: rest,
        settled: true,
    });
    assert!(
        matches!(out.as_slice(), [Output::Plan { request, from_q, .. }] if request.request_id == 3 && *from_q == rest),
        "{out:?}"
    );
}

#[test]
fn a_preempting_request_is_planned_from_the_predicted_rest_at_once_but_not_after_a_stop() {
    let mut d = holding();
    d.on_request(&request(1, MotionKind::GoHome));
    d.on_plan(d.epoch(), Ok(motion(1)));
    d.on_event(&Event::Started { request_id: 1 });
    d.on_request(&request(2, MotionKind::GoHome));
    let mut rest = PANDA.ready_q_rad;
    rest[1] = -0.5;
    let out = d.on_event(&Event::Stopping { rest });
    assert!(
        matches!(out.as_slice(), [Output::Plan { request, from_q, .. }] if request.request_id == 2 && *from_q == rest),
        "{out:?}"
    );
    // An operator's stop: nothing is planned behind it until it is answered.
    let mut d = holding();
    d.on_request(&request(1, MotionKind::GoHome));
    d.on_plan(d.epoch(), Ok(motion(1)));
    d.on_event(&Event::Started { request_id: 1 });
    d.on_stop(&StopRequest {
        request_id: 3,
        ..Default::default()
    });
    assert!(d.on_event(&Event::Stopping { rest }).is_empty());
}

/// Request 1 runs; request 2 preempts it: 1 is cut short and 2 planned from the braking's rest.
fn preempted_for_a_second_request() -> (Dispatcher, [f64; DOF]) {
    let mut d = holding();
    d.on_request(&request(1, MotionKind::GoHome));
    d.on_plan(d.epoch(), Ok(motion(1)));
    d.on_event(&Event::Started { request_id: 1 });
    d.on_request(&request(2, MotionKind::GoHome));
    let rest = PANDA.ready_q_rad;
    d.on_event(&Event::Stopping { rest });
    d.on_event(&Event::Preempted { request_id: 1 });
    (d, rest)
}

#[test]
fn a_request_during_a_preemptions_braking_supersedes_the_plan_that_starts_at_its_end() {
    // 1 runs; 2 preempts it and is planned from the predicted rest, then handed on (the control
    // thread queues it for the braking's end); 3 comes during the braking.
    let (mut d, rest) = preempted_for_a_second_request();
    let out = d.on_plan(d.epoch(), Ok(motion(2)));
    assert!(matches!(
        out.as_slice(),
        [Output::Control(Command::Start(_))]
    ));
    assert!(d.on_request(&request(3, MotionKind::GoHome)).is_empty());
    // The braking ends and 2 starts in the same cycle: 2 makes way for 3, which is not planned
    // while 2 moves (the control thread would refuse its start as busy).
    let out = d.on_event(&Event::Stopped {
        stop_s: 0.1,
        at: rest,
        settled: true,
    });
    assert!(
        out.iter()
            .any(|o| matches!(o, Output::Control(Command::Preempt))),
        "{out:?}"
    );
    assert!(
        !out.iter().any(|o| matches!(o, Output::Plan { .. })),
        "{out:?}"
    );
    d.on_event(&Event::Started { request_id: 2 });
    let out = d.on_event(&Event::Stopping { rest });
    assert!(
        matches!(out.as_slice(), [Output::Plan { request, .. }] if request.request_id == 3),
        "{out:?}"
    );
    let out = d.on_event(&Event::Preempted { request_id: 2 });
    assert_eq!(
        statuses(&out),
        [(2, Some(MotionState::Failed), Some(FailureReason::Preempted))]
    );
}

#[test]
fn a_plan_dropped_by_a_stop_before_it_started_leaves_nothing_to_preempt_after_the_resume() {
    // 2 is handed on for the end of 1's braking; the operator's stop drops it there.
    let (mut d, rest) = preempted_for_a_second_request();
    d.on_plan(d.epoch(), Ok(motion(2)));
    stop(&mut d, 5);
    d.on_event(&Event::Preempted { request_id: 2 });
    d.on_event(&Event::Stopped {
        stop_s: 0.1,
        at: rest,
        settled: true,
    });
    d.on_request(&request(6, MotionKind::Resume));
    d.on_event(&Event::Resumed {
        request_id: 6,
        at: rest,
    });
    // Nothing runs or starts: the next request is planned at once, no preemption first.
    let out = d.on_request(&request(7, MotionKind::GoHome));
    assert!(
        matches!(out.as_slice(), [Output::Plan { request, .. }] if request.request_id == 7),
        "{out:?}"
    );
}

#[test]
fn a_motion_whose_start_was_never_heard_ends_with_its_end() {
    // The control thread's Started was lost: its Finished still ends the motion, and the next
    // request is planned at once rather than preempting a motion that is over.
    let mut d = holding();
    d.on_request(&request(1, MotionKind::GoHome));
    d.on_plan(d.epoch(), Ok(motion(1)));
    d.on_event(&Event::Finished {
        request_id: 1,
        outcome: Outcome::Done,
        at: PANDA.ready_q_rad,
    });
    let out = d.on_request(&request(2, MotionKind::GoHome));
    assert!(
        matches!(out.as_slice(), [Output::Plan { request, .. }] if request.request_id == 2),
        "{out:?}"
    );
}

#[test]
fn a_braking_whose_cut_motion_was_never_heard_ending_ends_holding() {
    // 1 runs; the operator stops it; the control thread's Preempted is lost. At rest nothing
    // runs: after the resume the next request is planned at once, not preempting 1.
    let mut d = holding();
    d.on_request(&request(1, MotionKind::GoHome));
    d.on_plan(d.epoch(), Ok(motion(1)));
    d.on_event(&Event::Started { request_id: 1 });
    stop(&mut d, 5);
    let rest = PANDA.ready_q_rad;
    d.on_event(&Event::Stopped {
        stop_s: 0.1,
        at: rest,
        settled: true,
    });
    d.on_request(&request(6, MotionKind::Resume));
    d.on_event(&Event::Resumed {
        request_id: 6,
        at: rest,
    });
    let out = d.on_request(&request(7, MotionKind::GoHome));
    assert!(
        matches!(out.as_slice(), [Output::Plan { request, .. }] if request.request_id == 7),
        "{out:?}"
    );
}

fn stop(d: &mut Dispatcher, request_id: u64) -> Vec<Output> {
    d.on_stop(&StopRequest {
        request_id,
        ..Default::default()
    })
}

#[test]
fn a_stop_stays_in_force_until_a_resume_and_drops_what_came_before_it() {
    let mut d = holding();
    d.on_request(&request(1, MotionKind::GoHome));
    d.on_plan(d.epoch(), Ok(motion(1)));
    d.on_event(&Event::Started { request_id: 1 });
    // A request preempting the motion is waiting for the rest when the operator stops.
    d.on_request(&request(2, MotionKind::PointAt));
    let out = stop(&mut d, 3);
    assert_eq!(
        statuses(&out),
        [(2, Some(MotionState::Failed), Some(FailureReason::Stopped))]
    );
    let out = d.on_event(&Event::Preempted { request_id: 1 });
    assert_eq!(
        statuses(&out),
        [(1, Some(MotionState::Failed), Some(FailureReason::Stopped))]
    );
    // Sent while the stop brakes, and after it: refused by name, never planned.
    let refused = (Some(MotionState::Failed), Some(FailureReason::Stopped));
    let out = d.on_request(&request(4, MotionKind::PointAt));
    assert_eq!(statuses(&out), [(4, refused.0, refused.1)]);
    let Some(Output::Status(s)) = out.first() else {
        panic!("{out:?}")
    };
    assert_eq!(
        s.detail.as_str(),
        "stopped by stop 3: an operator's stop is in force: resume first (igrasp arm resume)"
    );
    let out = d.on_event(&Event::Stopped {
        stop_s: 0.2,
        at: PANDA.ready_q_rad,
        settled: true,
    });
    assert_eq!(
        statuses(&out),
        [(3, Some(MotionState::Done), Some(FailureReason::None))]
    );
    assert!(
        !out.iter().any(|o| matches!(o, Output::Plan { .. })),
        "{out:?}"
    );
    let out = d.on_request(&request(5, MotionKind::GoHome));
    assert_eq!(statuses(&out), [(5, refused.0, refused.1)]);
    // A resume is the control thread's to answer; until then the stop holds.
    let out = d.on_request(&request(6, MotionKind::Resume));
    assert!(
        matches!(
            out.as_slice(),
            [Output::Control(Command::Resume { request_id: 6 })]
        ),
        "{out:?}"
    );
    assert_eq!(d.stopped_by(), Some(3));
    let out = d.on_event(&Event::Resumed {
        request_id: 6,
        at: PANDA.ready_q_rad,
    });
    assert_eq!(
        statuses(&out),
        [(6, Some(MotionState::Done), Some(FailureReason::None))]
    );
    assert!(matches!(
        d.on_request(&request(7, MotionKind::GoHome)).as_slice(),
        [Output::Plan { .. }]
    ));
}

#[test]
fn a_stop_sent_after_a_resume_holds_once_the_resume_is_answered() {
    let mut d = holding();
    stop(&mut d, 1);
    d.on_event(&Event::Stopped {
        stop_s: 0.0,
        at: PANDA.ready_q_rad,
        settled: true,
    });
    d.on_request(&request(2, MotionKind::Resume));
    // The operator stops again before the control thread answered the resume.
    stop(&mut d, 3);
    let out = d.on_event(&Event::Resumed {
        request_id: 2,
        at: PANDA.ready_q_rad,
    });
    let Some(Output::Status(s)) = out.first() else {
        panic!("{out:?}")
    };
    assert_eq!(s.detail.as_str(), "resumed, then stopped again by stop 3");
    assert_eq!(d.stopped_by(), Some(3));
    let refused = d.on_request(&request(4, MotionKind::GoHome));
    assert_eq!(
        statuses(&refused),
        [(4, Some(MotionState::Failed), Some(FailureReason::Stopped))]
    );
}

/// Request `request_id`: a grasp of the can.
fn grasp_of_can(request_id: u64) -> MotionRequest {
    MotionRequest {
        object_id: 7,
        gripper_width_m: 0.066,
        ..request(request_id, MotionKind::Grasp)
    }
}

#[test]
fn a_scene_too_old_plans_nothing_and_a_grasp_that_closed_carries_its_object() {
    let mut d = holding();
    // Seen 3 s ago: older than the 2 s allowed.
    d.on_grounding(
        vec![super::super::scene::tests::CAN],
        monotonic_now_ns() - 3_000_000_000,
    );
    let out = d.on_request(&request(1, MotionKind::GoHome));
    assert_eq!(
        statuses(&out),
        [(
            1,
            Some(MotionState::Failed),
            Some(FailureReason::StaleScene)
        )]
    );
    // Seen now: planned among its objects; the grasp's object is then in the hand.
    d.on_grounding(vec![super::super::scene::tests::CAN], monotonic_now_ns());
    let grasp = grasp_of_can(2);
    let out = d.on_request(&grasp);
    let Some(Output::Plan { world, .. }) = out.first() else {
        panic!("{out:?}")
    };
    assert_eq!((world.obstacles.len(), world.held), (1, None));
    d.on_plan(d.epoch(), Ok(motion(2)));
    d.on_event(&Event::Started { request_id: 2 });
    d.on_event(&Event::Finished {
        request_id: 2,
        outcome: Outcome::Done,
        at: PANDA.ready_q_rad,
    });
    let out = d.on_request(&request(3, MotionKind::GoHome));
    let Some(Output::Plan { world, .. }) = out.first() else {
        panic!("{out:?}")
    };
    assert_eq!(world.held.map(|h| h.id), Some(7));
}

#[test]
fn a_request_preempting_a_grasp_that_closed_is_planned_with_the_object_in_the_hand() {
    let mut d = holding();
    d.on_grounding(vec![super::super::scene::tests::CAN], monotonic_now_ns());
    d.on_request(&grasp_of_can(1));
    d.on_plan(d.epoch(), Ok(motion(1)));
    d.on_event(&Event::Started { request_id: 1 });
    d.on_event(&Event::Gripper {
        request_id: 1,
        action: GripperAction::Grasp,
        width_m: 0.066,
        force_n: 20.0,
    });
    let mut hand = Snapshot::unheard();
    (hand.grasped, hand.gripper_width_m) = (true, 0.066);
    d.on_snapshot(&hand);
    // Taken over mid-lift: home is planned the moment the stop begins, holding the can.
    d.on_request(&request(2, MotionKind::GoHome));
    let out = d.on_event(&Event::Stopping {
        rest: PANDA.ready_q_rad,
    });
    let Some(Output::Plan { request, world, .. }) = out.first() else {
        panic!("{out:?}")
    };
    assert_eq!((request.request_id, world.held.map(|h| h.id)), (2, Some(7)));
}

#[test]
fn a_recovery_cancelled_by_a_stop_is_answered_as_stopped() {
    let mut d = holding();
    d.on_event(&Event::Faulted {
        fault: FaultRecord::plain(shm_types::FaultCode::ArmReflex),
        aborted: None,
        raised: 1,
    });
    d.on_request(&request(1, MotionKind::Recover));
    stop(&mut d, 2);
    let out = d.on_event(&Event::Refused {
        request_id: 1,
        why: Refusal::Stopped,
    });
    assert_eq!(
        statuses(&out),
        [(1, Some(MotionState::Failed), Some(FailureReason::Stopped))]
    );
    let Some(Output::Status(s)) = out.first() else {
        panic!("{out:?}")
    };
    assert_eq!(s.detail.as_str(), "cancelled by stop 2: recover again");
}

#[test]
fn in_a_fault_motions_are_refused_and_every_recovery_is_answered() {
    let mut d = holding();
    d.on_event(&Event::Faulted {
        fault: FaultRecord::plain(shm_types::FaultCode::ArmLost),
        aborted: None,
        raised: 1,
    });
    let out = d.on_request(&request(1, MotionKind::PointAt));
    assert_eq!(
        statuses(&out),
        [(
            1,
            Some(MotionState::Failed),
            Some(FailureReason::ControllerFault)
        )]
    );
    d.on_request(&request(2, MotionKind::Recover));
    d.on_request(&request(3, MotionKind::Recover));
    let out = d.on_event(&Event::Recovered {
        request_id: 3,
        at: PANDA.ready_q_rad,
    });
    let answered: Vec<_> = statuses(&out).iter().map(|s| s.0).collect();
    assert_eq!(answered, [2, 3]);
    assert!(matches!(
        d.on_request(&request(4, MotionKind::GoHome)).as_slice(),
        [Output::Plan { .. }]
    ));
}

#[test]
fn a_recovery_the_arm_cannot_carry_out_fails_every_recovery_it_spent_saying_why() {
    let mut d = holding();
    d.on_event(&Event::Faulted {
        fault: FaultRecord::plain(shm_types::FaultCode::ArmReflex),
        aborted: None,
        raised: 1,
    });
    d.on_request(&request(2, MotionKind::Recover));
    d.on_request(&request(3, MotionKind::Recover));
    // Asked after 3, still on its way to the control thread when 3 is refused.
    d.on_request(&request(6, MotionKind::Recover));
    let why = Refusal::RecoveryImpossible {
        why: "the robot's user stop is pressed: release it",
    };
    let out = d.on_event(&Event::Refused { request_id: 3, why });
    let fault = (
        Some(MotionState::Failed),
        Some(FailureReason::ControllerFault),
    );
    assert_eq!(
        statuses(&out),
        [(2, fault.0, fault.1), (3, fault.0, fault.1)]
    );
    let Some(Output::Status(s)) = out.first() else {
        panic!("{out:?}")
    };
    assert_eq!(
        s.detail.as_str(),
        "the arm cannot recover now: the robot's user stop is pressed: release it; \
         recover again once it can"
    );
    // 6 waits for its own answer; a duplicate answer is no answer.
    let recovered = |id| Event::Recovered {
        request_id: id,
        at: PANDA.ready_q_rad,
    };
    assert_eq!(statuses(&d.on_event(&recovered(3))), []);
    assert_eq!(
        statuses(&d.on_event(&recovered(6))),
        [(6, Some(MotionState::Done), Some(FailureReason::None))]
    );
}
