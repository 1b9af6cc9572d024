//! A rerun recording of a run (`recording.rrd` beside the pictures, built with the `rerun`
//! feature), for scrubbing through the run in the rerun viewer: the camera in the 3D scene with
//! its colour and depth images, the candidates' boxes (orange once pointed at, green once
//! grasped) and the frame's points in colour, the world's objects where they stood and where
//! they ended, the arm's links over time, the belief as bars and one line per candidate of the
//! first grounding, every question and answer, and the verdict.
//!
//! One timeline, `time`: seconds since the first thing seen, CLOCK_MONOTONIC of the host (the
//! frame's exposure, the planner's events and the controller's states are all stamped on it).
//! The 3D scene is the robot base frame: x forward, y left, z up, metres.

use crate::watch::seen::Seen;
use rerun::{RecordingStream, RecordingStreamResult};
use robot_model::ArmChain;
use shm_types::{DialogueEventKind, TrueObject};
use std::path::Path;

/// The timeline of every row.
const TIME: &str = "time";

/// The point cloud takes every this many pixels along a row and a column.
const POINT_STRIDE: usize = 4;

/// Points this far below the table are left out of the cloud, m.
const TABLE_MARGIN_M: f64 = 0.05;

/// The arm is recorded at most this often, ns. (The controller publishes its state every 50 ms
/// and at every change of mode, so in practice every state it published is recorded.)
const ARM_PERIOD_NS: u64 = 10_000_000;

const WHITE: [u8; 3] = [255, 255, 255];
const ORANGE: [u8; 3] = [255, 153, 0];
const GREEN: [u8; 3] = [32, 192, 32];
const GREY: [u8; 3] = [160, 160, 160];

/// Why a recording could not be written.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// The arm's model, for its links' positions.
    #[error("the Panda model: {0}")]
    Model(#[from] robot_model::ModelError),
    /// Opening the file or logging into it.
    #[error("{0}")]
    Stream(#[from] rerun::RecordingStreamError),
    /// Writing what was logged out to the file.
    #[error("writing out: {0}")]
    Flush(#[from] rerun::sink::SinkFlushError),
}

/// Writes the recording of `seen` into `file`.
pub fn write(file: &Path, seen: &Seen) -> Result<(), RecordingError> {
    let chain = robot_model::PANDA.chain()?;
    let rec = rerun::RecordingStreamBuilder::new("igrasp")
        .with_blueprint(layout())
        .save(file)?;
    record(&rec, seen, &chain)?;
    Ok(rec.flush_blocking()?)
}

/// The viewer's layout: the camera and the 3D scene; the belief and the joints over time; the
/// dialogue and the verdict.
fn layout() -> rerun::blueprint::Blueprint {
    use rerun::blueprint::{
        BarChartView, ContainerLike, Horizontal, Spatial2DView, Spatial3DView, TextDocumentView,
        TextLogView, TimeSeriesView, Vertical,
    };
    let column = |views: Vec<ContainerLike>| ContainerLike::from(Vertical::new(views));
    rerun::blueprint::Blueprint::new(
        Horizontal::new([
            column(vec![
                // The colour image and its boxes (the depth image is in the file, not in a view).
                Spatial2DView::new("camera")
                    .with_origin("world/camera/image")
                    .with_contents(["+ $origin/**", "- $origin/depth"])
                    .into(),
                // The coloured cloud rather than the depth image's own, which holds the floor.
                Spatial3DView::new("scene (base frame)")
                    .with_origin("world")
                    .with_contents(["+ $origin/**", "- $origin/camera/image/depth"])
                    .into(),
            ]),
            column(vec![
                TimeSeriesView::new("belief per candidate")
                    .with_origin("belief")
                    .into(),
                BarChartView::new("belief")
                    .with_origin("belief_bars")
                    .into(),
                TimeSeriesView::new("joint angles (rad)")
                    .with_origin("arm/q")
                    .into(),
            ]),
            column(vec![
                TextLogView::new("dialogue").with_origin("dialogue").into(),
                TextDocumentView::new("verdict")
                    .with_origin("verdict")
                    .into(),
            ]),
        ])
        .with_column_shares([0.4, 0.35, 0.25]),
    )
}

/// Logs everything of `seen` into `rec`.
pub fn record(rec: &RecordingStream, seen: &Seen, chain: &ArmChain) -> RecordingStreamResult<()> {
    let t0 = start_ns(seen);
    let at = |ns: u64| rec.set_duration_secs(TIME, ns.saturating_sub(t0) as f64 * 1e-9);
    rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
    at(t0);
    if let Some(t) = &seen.truth {
        let placed: Vec<_> = t
            .objects()
            .iter()
            .map(|o| (o.position_in_base_m, yawed(o)))
            .collect();
        log_objects(rec, t.objects(), t.target as usize, &placed)?;
    }
    if let Some((header, payload)) = &seen.frame {
        at(header.capture_time_ns);
        let c = &header.camera_in_base;
        rec.log(
            "world/camera",
            &rerun::Transform3D::from_translation_rotation(
                f32s(c.translation_m),
                rerun::Quaternion::from_xyzw(f32s(c.rotation_xyzw)),
            ),
        )?;
        let (w, h) = (header.width, header.height);
        let i = &header.intrinsics;
        rec.log(
            "world/camera/image",
            &rerun::Pinhole::from_focal_length_and_resolution(
                [i.fx as f32, i.fy as f32],
                [w as f32, h as f32],
            )
            .with_principal_point([i.cx as f32, i.cy as f32]),
        )?;
        // The watcher kept a frame whose header matched its payload; the slices are checked
        // again here so that no index below can go past them.
        let pixels = w as usize * h as usize;
        if let (Some(rgb), Some(depth)) = (
            payload.get(..3 * pixels),
            payload.get(3 * pixels..5 * pixels),
        ) {
            rec.log(
                "world/camera/image/rgb",
                &rerun::Image::from_rgb24(rgb.to_vec(), [w, h]),
            )?;
            rec.log(
                "world/camera/image/depth",
                &rerun::DepthImage::from_gray16(depth.to_vec(), [w, h])
                    .with_meter((1.0 / header.depth_scale_m) as f32),
            )?;
            // The table is where the world's objects stand (their frames' z); without a truth,
            // every point.
            let table_z = seen.truth.as_ref().and_then(|t| {
                t.objects()
                    .iter()
                    .map(|o| o.position_in_base_m[2])
                    .min_by(f64::total_cmp)
            });
            let lowest = table_z.map_or(f64::NEG_INFINITY, |z| z - TABLE_MARGIN_M);
            log_points(rec, header, rgb, depth, lowest)?;
        }
        log_boxes(rec, seen, &[], None)?;
    }
    log_dialogue(rec, seen, &at)?;
    log_arm(rec, seen, chain, &at)?;
    if let (Some(t), Some(p)) = (&seen.truth, &seen.poses) {
        at(p_time(seen));
        let placed: Vec<_> = t
            .objects()
            .iter()
            .map(|o| {
                p.objects()
                    .iter()
                    .find(|p| p.id == o.id)
                    .map_or((o.position_in_base_m, yawed(o)), |p| {
                        (p.position_in_base_m, p.orientation_xyzw)
                    })
            })
            .collect();
        log_objects(rec, t.objects(), t.target as usize, &placed)?;
    }
    rec.log_static("verdict", &rerun::TextDocument::new(seen.verdict()))
}

/// The earliest stamp seen, CLOCK_MONOTONIC ns.
fn start_ns(seen: &Seen) -> u64 {
    let frame = seen.frame.as_ref().map(|(h, _)| h.capture_time_ns);
    let event = seen.events.first().map(|e| e.time_ns);
    let arm = seen.joints.first().map(|s| s.stamp_ns);
    [frame, event, arm]
        .into_iter()
        .flatten()
        .filter(|&ns| ns > 0)
        .min()
        .unwrap_or(0)
}

/// When the world's final poses are shown: after the last event or state, ns.
fn p_time(seen: &Seen) -> u64 {
    let event = seen.events.last().map_or(0, |e| e.time_ns);
    let arm = seen.joints.last().map_or(0, |s| s.stamp_ns);
    event.max(arm)
}

fn f32s<const N: usize>(v: [f64; N]) -> [f32; N] {
    v.map(|x| x as f32)
}

/// The orientation of `o` as the scene stood it: its yaw about the base z, quaternion (x, y, z, w).
fn yawed(o: &TrueObject) -> [f64; 4] {
    let (s, c) = (0.5 * o.yaw_rad).sin_cos();
    [0.0, 0.0, s, c]
}

/// The world's objects as boxes standing at `placed` (each object frame's origin, its footprint
/// centre, and orientation xyzw, base frame), the target green.
fn log_objects(
    rec: &RecordingStream,
    objects: &[TrueObject],
    target: usize,
    placed: &[([f64; 3], [f64; 4])],
) -> RecordingStreamResult<()> {
    let centres = objects.iter().zip(placed).map(|(o, (p, q))| {
        // The box's centre is half its height above the footprint, along the object's z.
        let pose = shm_types::Pose {
            translation_m: *p,
            rotation_xyzw: *q,
        };
        let up = pose.rotate([0.0, 0.0, 0.5 * o.size_m[2]]);
        f32s([p[0] + up[0], p[1] + up[1], p[2] + up[2]])
    });
    let halves = objects.iter().map(|o| f32s(o.size_m.map(|s| 0.5 * s)));
    rec.log(
        "world/objects",
        &rerun::Boxes3D::from_centers_and_half_sizes(centres, halves)
            .with_quaternions(
                placed
                    .iter()
                    .map(|(_, q)| rerun::Quaternion::from_xyzw(f32s(*q))),
            )
            .with_labels(objects.iter().map(crate::watch::seen::describe))
            .with_colors((0..objects.len()).map(|k| {
                let [r, g, b] = if k == target { GREEN } else { GREY };
                rerun::Color::from_rgb(r, g, b)
            })),
    )
}

/// Every [`POINT_STRIDE`]-th pixel of the frame with a depth reading, back-projected into the
/// base frame as perception does it, in its colour; only points at or above `lowest_z_m`
/// (base z, m): the floor seen past the table would dwarf the workspace.
fn log_points(
    rec: &RecordingStream,
    header: &shm_types::CameraFrameHeader,
    rgb: &[u8],
    depth: &[u8],
    lowest_z_m: f64,
) -> RecordingStreamResult<()> {
    let camera = shm_types::PinholeCamera::of(header);
    let (w, h) = (header.width as usize, header.height as usize);
    let (mut points, mut colours) = (Vec::new(), Vec::new());
    for v in (0..h).step_by(POINT_STRIDE) {
        for u in (0..w).step_by(POINT_STRIDE) {
            let k = v * w + u;
            let units = u16::from_le_bytes([depth[2 * k], depth[2 * k + 1]]);
            if units == 0 {
                continue;
            }
            let d = f64::from(units) * header.depth_scale_m;
            let p = camera.back_project(u as f64 + 0.5, v as f64 + 0.5, d);
            if p[2] < lowest_z_m {
                continue;
            }
            points.push(f32s(p));
            colours.push(rerun::Color::from_rgb(
                rgb[3 * k],
                rgb[3 * k + 1],
                rgb[3 * k + 2],
            ));
        }
    }
    rec.log(
        "world/points",
        &rerun::Points3D::new(points)
            .with_colors(colours)
            .with_radii([0.002f32]),
    )
}

/// The candidates' boxes in the image: white, orange once pointed at, green once grasped.
fn log_boxes(
    rec: &RecordingStream,
    seen: &Seen,
    pointed: &[usize],
    grasped: Option<usize>,
) -> RecordingStreamResult<()> {
    let Some(g) = &seen.grounding else {
        return Ok(());
    };
    let objects = g.objects();
    let colour = |k: usize| {
        let [r, g, b] = if Some(k) == grasped {
            GREEN
        } else if pointed.contains(&k) {
            ORANGE
        } else {
            WHITE
        };
        rerun::Color::from_rgb(r, g, b)
    };
    rec.log(
        "world/camera/image/boxes",
        &rerun::Boxes2D::from_mins_and_sizes(
            objects
                .iter()
                .map(|o| [o.bbox_px[0] as f32, o.bbox_px[1] as f32]),
            objects.iter().map(|o| {
                [
                    (o.bbox_px[2] - o.bbox_px[0]) as f32,
                    (o.bbox_px[3] - o.bbox_px[1]) as f32,
                ]
            }),
        )
        .with_labels(
            objects
                .iter()
                .enumerate()
                .map(|(k, o)| format!("{} s={:.2}", seen.candidate_label(k), o.target_score)),
        )
        .with_colors((0..objects.len()).map(colour)),
    )
}

/// Every event as a line of text; the belief after each answer as bars and one line per
/// candidate; the image's boxes again when the robot points or grasps.
fn log_dialogue(
    rec: &RecordingStream,
    seen: &Seen,
    at: &impl Fn(u64),
) -> RecordingStreamResult<()> {
    let n = seen
        .events
        .iter()
        .map(|e| e.belief().len())
        .max()
        .unwrap_or(0);
    for k in 0..n {
        rec.log_static(
            format!("belief/candidate_{k}"),
            &rerun::SeriesLines::new().with_names([seen.candidate_label(k)]),
        )?;
    }
    let (mut pointed, mut grasped) = (Vec::new(), None);
    for e in &seen.events {
        let Ok(kind) = e.kind() else { continue };
        at(e.time_ns);
        let level = match kind {
            DialogueEventKind::GraspFailed
            | DialogueEventKind::Declined
            | DialogueEventKind::GaveUp => rerun::TextLogLevel::WARN,
            _ => rerun::TextLogLevel::INFO,
        };
        rec.log(
            "dialogue",
            &rerun::TextLog::new(format!("{kind:?}: {}", e.text.as_str())).with_level(level),
        )?;
        if matches!(
            kind,
            DialogueEventKind::Started
                | DialogueEventKind::Heard
                | DialogueEventKind::Regrounded
                | DialogueEventKind::GraspFailed
        ) {
            rec.log("belief_bars", &rerun::BarChart::new(e.belief().to_vec()))?;
            // A line per candidate of the first grounding: after a new description the
            // dialogue's candidates are re-indexed, so each is matched by where it stands.
            for (k, p) in e.belief().iter().enumerate() {
                if let Some(j) = seen.candidate_near(e.centroid_in_base_m[k]) {
                    rec.log(format!("belief/candidate_{j}"), &rerun::Scalars::single(*p))?;
                }
            }
        }
        // The dialogue's candidates are re-indexed when a new description is grounded: the
        // box is the first grounding's candidate standing where the event's does.
        let about = e
            .object()
            .filter(|&k| k < e.belief().len())
            .and_then(|k| seen.candidate_near(e.centroid_in_base_m[k]));
        let changed = match (kind, about) {
            (DialogueEventKind::Asked, Some(k)) if !pointed.contains(&k) => {
                pointed.push(k);
                true
            }
            (DialogueEventKind::Grasping, Some(k)) => {
                grasped = Some(k);
                true
            }
            _ => false,
        };
        if changed {
            log_boxes(rec, seen, &pointed, grasped)?;
        }
    }
    Ok(())
}

/// The measured joint angles, one line per joint, and the arm's link origins in 3D (the base,
/// each joint's frame, the TCP), at most every [`ARM_PERIOD_NS`].
fn log_arm(
    rec: &RecordingStream,
    seen: &Seen,
    chain: &ArmChain,
    at: &impl Fn(u64),
) -> RecordingStreamResult<()> {
    for j in 0..7 {
        rec.log_static(
            format!("arm/q/q{}", j + 1),
            &rerun::SeriesLines::new().with_names([format!("q{} (rad)", j + 1)]),
        )?;
    }
    let mut next = 0;
    for s in &seen.joints {
        if s.stamp_ns < next {
            continue;
        }
        next = s.stamp_ns + ARM_PERIOD_NS;
        at(s.stamp_ns);
        for (j, q) in s.q_rad.iter().enumerate() {
            rec.log(format!("arm/q/q{}", j + 1), &rerun::Scalars::single(*q))?;
        }
        let frames = chain.forward(&s.q_rad);
        let strip: Vec<[f32; 3]> = std::iter::once([0.0; 3])
            .chain(frames.links.iter().chain([&frames.tcp]).map(|t| {
                let v = t.translation.vector;
                [v.x as f32, v.y as f32, v.z as f32]
            }))
            .collect();
        rec.log(
            "world/arm",
            &rerun::LineStrips3D::new([strip]).with_radii([0.02f32]),
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests;
