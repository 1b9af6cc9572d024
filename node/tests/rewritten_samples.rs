//! A hostile publisher that keeps writing into a sample after sending it: the subscriber copies
//! each sample out once, validates the copy and hands out only the copy, so a rewrite before the
//! read is just another sample (checked), and a rewrite after it changes nothing that is used.
//! A camera frame's header likewise: its bounds come from the copy, so rewriting the header in
//! shared memory cannot make a reader index past the pixels.

use iceoryx2::prelude::*;
use igrasp_config::Config;
use node::ipc::Ipc;
use shm_types::{ArmState, CameraFrameHeader, Message, Topic, frame_payload_len};

fn ipc(tag: &str) -> Ipc {
    let mut config = Config::defaults().unwrap();
    config.ipc.prefix = format!("t_rewrite_{tag}");
    Ipc::open(&format!("rewrite_{tag}"), &config.ipc).unwrap()
}

fn valid_state(seq: u64) -> ArmState {
    ArmState {
        seq,
        q: [0.0, -0.78, 0.0, -2.36, 0.0, 1.57, 0.78],
        control_command_success_rate: 1.0,
        ..Default::default()
    }
}

#[test]
fn a_sample_rewritten_after_sending_is_checked_as_read_and_the_copy_never_changes() {
    let ipc = ipc("state");
    let mut subscriber = ipc.subscriber::<ArmState>().unwrap();
    let q = Config::defaults().unwrap().ipc.qos.arm_state;
    let service = ipc
        .node()
        .service_builder(&ServiceName::new(ArmState::TOPIC.service_name()).unwrap())
        .publish_subscribe::<ArmState>()
        .subscriber_max_buffer_size(q.buffer)
        .history_size(q.history)
        .max_publishers(q.max_publishers)
        .max_subscribers(q.max_subscribers)
        .open()
        .unwrap();
    let hostile = service.publisher_builder().create().unwrap();
    let send_keeping_a_pointer = |state: ArmState| -> *mut ArmState {
        let mut sample = hostile.loan_uninit().unwrap();
        let ptr = sample.payload_mut().as_mut_ptr();
        sample.write_payload(state).send().unwrap();
        ptr
    };

    // Rewritten before the subscriber reads it: the copy is what gets checked, and refused.
    let ptr = send_keeping_a_pointer(valid_state(1));
    // SAFETY: the hostile writer's own, still mapped chunk; the reader copies it volatile.
    unsafe { (*ptr).dq[3] = f64::NAN };
    assert_eq!(subscriber.receive().unwrap(), None);
    assert_eq!(subscriber.gate().rejected(), 1);

    // Rewritten after the read: the copy handed out is the validated one.
    let ptr = send_keeping_a_pointer(valid_state(2));
    let copy = subscriber.receive().unwrap().expect("a valid state");
    // SAFETY: as above.
    unsafe {
        (*ptr).q = [f64::INFINITY; 7];
        (*ptr).seq = 999;
    }
    assert_eq!(copy, valid_state(2));
    assert_eq!(subscriber.gate().accepted(), 1);
}

#[test]
fn a_frame_header_rewritten_in_shared_memory_cannot_move_the_bounds() {
    let ipc = ipc("frame");
    let (w, h) = (64, 48);
    let header = CameraFrameHeader {
        width: w,
        height: h,
        ..Default::default()
    };
    let mut subscriber = ipc.frame_subscriber(frame_payload_len(w, h)).unwrap();
    let q = Config::defaults().unwrap().ipc.qos.camera_frames;
    let service = ipc
        .node()
        .service_builder(&ServiceName::new(Topic::CameraFrames.service_name()).unwrap())
        .publish_subscribe::<[u8]>()
        .user_header::<CameraFrameHeader>()
        .subscriber_max_buffer_size(q.buffer)
        .history_size(q.history)
        .max_publishers(q.max_publishers)
        .max_subscribers(q.max_subscribers)
        .open()
        .unwrap();
    let hostile = service
        .publisher_builder()
        .initial_max_slice_len(header.payload_len())
        .create()
        .unwrap();
    let mut sample = hostile.loan_slice(header.payload_len()).unwrap();
    *sample.user_header_mut() = header;
    let header_in_shm: *mut CameraFrameHeader = sample.user_header_mut();
    sample.payload_mut().fill(7);
    sample.send().unwrap();

    let frame = subscriber.receive().unwrap().expect("a consistent frame");
    // SAFETY: the hostile writer's own chunk, still mapped; the reader holds a copy of the header.
    unsafe {
        (*header_in_shm).width = 10_000;
        (*header_in_shm).height = 10_000;
    }
    assert_eq!((frame.header().width, frame.header().height), (w, h));
    let view = frame
        .view()
        .expect("bounds from the copy still match the payload");
    assert_eq!(view.rgb_at(w - 1, h - 1).unwrap(), [7, 7, 7]);
    assert!(view.rgb_at(w, 0).is_err(), "outside the copied bounds");
}
