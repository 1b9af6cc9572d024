use super::*;
use crate::watch::seen::JointSample;
use rerun::log::{Chunk, LogMsg};
use shm_types::{
    CameraFrameHeader, DialogueEvent, GroundingResult, NO_OBJECT, ObjectGrounding, ObjectPoses,
    PlacedObject, SceneTruth, Text,
};
use std::collections::BTreeMap;

const T0_NS: u64 = 5_000_000_000;

/// Two apples, red (candidate 0) and green (candidate 1, the target); the robot asks the colour,
/// points at the green one, grasps it, and it rises.
fn seen() -> Seen {
    let mut truth = SceneTruth {
        target: 1,
        n_objects: 2,
        query: Text::new("give me the apple"),
        ..Default::default()
    };
    let mut grounding = GroundingResult {
        n_objects: 2,
        query_id: 1,
        ..Default::default()
    };
    let mut poses = ObjectPoses {
        n_objects: 2,
        ..Default::default()
    };
    for (k, y) in [0.1, -0.1].into_iter().enumerate() {
        truth.objects[k] = TrueObject {
            position_in_base_m: [0.5, y, 0.0],
            size_m: [0.08, 0.08, 0.08],
            id: k as u32,
            colors: [[2, 0][k], 0],
            category: Text::new("apple"),
            ..Default::default()
        };
        grounding.objects[k] = ObjectGrounding {
            id: 10 + k as u64,
            bbox_px: [1.0 + k as f64, 0.0, 2.0 + k as f64, 1.0],
            centroid_in_base_m: [0.5, y, 0.04],
            target_score: 0.5,
            ..Default::default()
        };
        poses.objects[k] = PlacedObject {
            id: k as u32,
            position_in_base_m: [0.5, y, if k == 1 { 0.3 } else { 0.0 }],
            orientation_xyzw: [0.0, 0.0, 0.0, 1.0],
            ..Default::default()
        };
    }
    let event = |ms: u64, kind: DialogueEventKind, object: u32, belief: [f64; 2], text: &str| {
        let mut e = DialogueEvent {
            time_ns: T0_NS + ms * 1_000_000,
            kind: kind as u8,
            object,
            n_objects: 2,
            text: Text::new(text),
            ..Default::default()
        };
        e.belief[..2].copy_from_slice(&belief);
        e.centroid_in_base_m[0] = [0.5, 0.1, 0.04];
        e.centroid_in_base_m[1] = [0.5, -0.1, 0.04];
        e
    };
    use DialogueEventKind as K;
    let events = vec![
        event(10, K::Started, NO_OBJECT, [0.5, 0.5], ""),
        event(20, K::Asked, NO_OBJECT, [0.5, 0.5], "red or green?"),
        event(30, K::Heard, NO_OBJECT, [0.05, 0.95], "it's green"),
        event(40, K::Asked, 1, [0.05, 0.95], "do you mean this one?"),
        event(50, K::Heard, NO_OBJECT, [0.01, 0.99], "yes"),
        event(60, K::Grasping, 1, [0.01, 0.99], ""),
        event(250, K::Grasped, 1, [0.01, 0.99], ""),
    ];
    let (w, h) = (4u32, 2u32);
    let header = CameraFrameHeader {
        capture_time_ns: T0_NS,
        width: w,
        height: h,
        depth_scale_m: 0.001,
        ..Default::default()
    };
    let joints = (0..200)
        .map(|i| JointSample {
            arm_seq: i,
            stamp_ns: T0_NS + 60_000_000 + i * 1_000_000,
            q_rad: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785].map(|q| q + i as f64 * 1e-3),
        })
        .collect();
    Seen {
        truth: Some(truth),
        grounding: Some(Box::new(grounding)),
        frame: Some((header, vec![128; (w * h * 5) as usize])),
        events,
        joints,
        poses: Some(poses),
        asked: Some("give me the apple".into()),
        ..Default::default()
    }
}

/// Per entity: (rows on the time timeline, their times in ns since the start; static rows).
fn rows(msgs: &[LogMsg]) -> BTreeMap<String, (Vec<i64>, usize)> {
    let mut out: BTreeMap<String, (Vec<i64>, usize)> = BTreeMap::new();
    for m in msgs {
        let LogMsg::ArrowMsg(_, arrow) = m else {
            continue;
        };
        let chunk = Chunk::from_arrow_msg(arrow).expect("a chunk");
        let entry = out
            .entry(
                chunk
                    .entity_path()
                    .to_string()
                    .trim_start_matches('/')
                    .to_owned(),
            )
            .or_default();
        if chunk.is_static() {
            entry.1 += chunk.num_rows();
        } else {
            let times = chunk
                .timelines()
                .get(&TIME.into())
                .expect("the time timeline");
            entry.0.extend_from_slice(times.times_raw());
        }
    }
    for (times, _) in out.values_mut() {
        times.sort_unstable();
    }
    out
}

#[test]
fn a_run_is_recorded_on_one_timeline_with_every_event_and_the_arm_at_most_every_10_ms() {
    let (rec, storage) = rerun::RecordingStreamBuilder::new("igrasp_test")
        .memory()
        .expect("a memory recording");
    let chain = robot_model::PANDA.chain().expect("the Panda");
    record(&rec, &seen(), &chain).expect("recorded");
    let rows = rows(&storage.take());
    let times = |entity: &str| rows.get(entity).map(|r| r.0.clone()).unwrap_or_default();
    let ms = |v: &[i64]| v.iter().map(|t| t / 1_000_000).collect::<Vec<_>>();

    assert_eq!(ms(&times("world/camera/image/rgb")), [0]);
    assert_eq!(ms(&times("world/camera/image/depth")), [0]);
    assert_eq!(ms(&times("world/points")), [0], "the point cloud");
    assert_eq!(ms(&times("world/camera/image")), [0], "the pinhole");
    assert_eq!(ms(&times("world/camera")), [0], "the camera's pose");
    // The boxes: at the frame, when the robot pointed at the green apple, when it grasped it.
    assert_eq!(ms(&times("world/camera/image/boxes")), [0, 40, 60]);
    assert_eq!(ms(&times("dialogue")), [10, 20, 30, 40, 50, 60, 250]);
    // The belief after the grounding and each answer.
    assert_eq!(ms(&times("belief_bars")), [10, 30, 50]);
    for k in 0..2 {
        let r = &rows[&format!("belief/candidate_{k}")];
        assert_eq!(ms(&r.0), [10, 30, 50]);
        assert_eq!(r.1, 1, "the candidate's series is named once");
    }
    // 200 states 1 ms apart from 60 ms: one every 10 ms.
    let arm: Vec<i64> = (0..20).map(|i| 60 + 10 * i).collect();
    assert_eq!(ms(&times("world/arm")), arm);
    for j in 1..=7 {
        assert_eq!(ms(&times(&format!("arm/q/q{j}"))), arm);
    }
    // Where the objects stood, and where they were after the last state.
    assert_eq!(ms(&times("world/objects")), [0, 259]);
    assert_eq!(rows["verdict"].1, 1);
    assert_eq!(rows["world"].1, 1, "the view's axes");
}

#[test]
fn the_recording_is_written_to_a_file() {
    let dir = std::env::temp_dir().join(format!("igrasp_recording_{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a folder");
    let file = dir.join("recording.rrd");
    write(&file, &seen()).expect("written");
    let bytes = std::fs::read(&file).expect("read back");
    let _ = std::fs::remove_dir_all(&dir);
    // An .rrd stream opens with its magic, then holds the images (40 B of pixels at least).
    assert_eq!(&bytes[..4], b"RRF2");
    assert!(bytes.len() > 1000, "{} bytes", bytes.len());
}
