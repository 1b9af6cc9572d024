//! Untrusted samples written into shared memory are rejected by the subscriber's gate: counted,
//! never handed out, never a panic; valid samples after them still get through.

use igrasp_config::Config;
use igrasp_tests::fixtures;
use igrasp_tests::harness::unique_prefix;
use node::ipc::Ipc;
use shm_types::{
    ArmState, DialogueQuestion, GroundingResult, MAX_OBJECTS, Message, Query, Rejection,
    TEXT_CAPACITY,
};
use std::time::{Duration, Instant};

fn ipc() -> Ipc {
    let mut config = Config::defaults().unwrap();
    config.ipc.prefix = unique_prefix("reject");
    Ipc::open("rejection_test", &config.ipc).unwrap()
}

/// Sends `bad` then `good`; the subscriber must yield exactly `good` and count one rejection.
fn rejects_then_admits<M: Message + PartialEq>(bad: M, good: M, why: impl Fn(&Rejection) -> bool) {
    let ipc = ipc();
    let publisher = ipc.publisher::<M>().unwrap();
    let mut subscriber = ipc.subscriber::<M>().unwrap();
    publisher.send(bad).unwrap();
    publisher.send(good).unwrap();
    let deadline = Instant::now() + Duration::from_secs(10);
    let received = loop {
        if let Some(s) = subscriber.receive().unwrap() {
            break s;
        }
        assert!(Instant::now() < deadline, "nothing received");
    };
    assert!(
        received == good,
        "the valid sample must come through unchanged"
    );
    assert!(subscriber.receive().unwrap().is_none());
    assert_eq!(
        (subscriber.gate().accepted(), subscriber.gate().rejected()),
        (1, 1)
    );
    let rejection = subscriber.gate().last_rejection().unwrap();
    assert!(why(&rejection), "unexpected rejection {rejection:?}");
}

#[test]
fn too_many_objects() {
    let mut bad = fixtures::grounding();
    bad.n_objects = MAX_OBJECTS as u32 + 1;
    rejects_then_admits::<GroundingResult>(bad, fixtures::grounding(), |r| {
        matches!(
            r,
            Rejection::CountOutOfRange {
                field: "grounding.n_objects",
                value: 33,
                ..
            }
        )
    });
}

#[test]
fn nan_and_infinity() {
    let mut bad = fixtures::arm_state();
    bad.q[3] = f64::NAN;
    rejects_then_admits::<ArmState>(bad, fixtures::arm_state(), |r| {
        *r == Rejection::NonFinite {
            field: "arm.q",
            index: 3,
        }
    });
    let mut bad = fixtures::grounding();
    bad.objects[7].target_score = f64::NEG_INFINITY;
    rejects_then_admits::<GroundingResult>(bad, fixtures::grounding(), |r| {
        *r == Rejection::NonFinite {
            field: "objects.target_score",
            index: 7,
        }
    });
}

#[test]
fn index_out_of_range() {
    let mut bad = fixtures::question();
    bad.offered_values[1] = 10;
    rejects_then_admits::<DialogueQuestion>(bad, fixtures::question(), |r| {
        matches!(
            r,
            Rejection::IndexOutOfRange {
                field: "question.offered_values",
                value: 10,
                len: 10
            }
        )
    });
}

#[test]
fn text_that_is_not_utf8_or_overlong() {
    let mut bad = fixtures::query();
    bad.text.bytes[5] = 0xfe;
    rejects_then_admits::<Query>(bad, fixtures::query(), |r| {
        matches!(
            r,
            Rejection::InvalidUtf8 {
                field: "query.text",
                valid_up_to: 5
            }
        )
    });
    let mut bad = fixtures::query();
    bad.text.len = TEXT_CAPACITY as u16 + 10;
    rejects_then_admits::<Query>(bad, fixtures::query(), |r| {
        matches!(
            r,
            Rejection::CountOutOfRange {
                field: "query.text",
                ..
            }
        )
    });
}

#[test]
fn inconsistent_camera_frames() {
    let ipc = ipc();
    let header = fixtures::camera_header();
    let publisher = ipc.frame_publisher(header.payload_len()).unwrap();
    let mut subscriber = ipc.frame_subscriber(header.payload_len()).unwrap();
    let mut bad = header;
    bad.intrinsics.fy = f64::NAN;
    publisher.send_with(bad, |p| p.fill(1)).unwrap();
    let payload = fixtures::camera_payload();
    publisher
        .send_with(header, |p| p.copy_from_slice(&payload))
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(10);
    let frame = loop {
        if let Some(f) = subscriber.receive().unwrap() {
            break f;
        }
        assert!(Instant::now() < deadline, "nothing received");
    };
    assert_eq!(frame.payload(), payload.as_slice());
    assert_eq!(subscriber.gate().rejected(), 1);
    let too_big = shm_types::CameraFrameHeader {
        width: 65,
        ..header
    };
    assert!(
        publisher.send_with(too_big, |_| {}).is_err(),
        "the pre-sized segment must refuse a larger frame, not remap"
    );
}
