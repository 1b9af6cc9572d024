//! `sim camera`: RGB-D frames of the scene where the arm's world has moved its objects, or of a
//! recording, at the configured rate; and the world's truth on its own service.

use super::other;
use crate::recorded::Recording;
use crate::{Renderer, Scene, SensorNoise};
use core::time::Duration;
use node::ipc::FramePublisher;
use node::process::{CommonArgs, Process, ProcessError};
use shm_types::{
    CameraFrameHeader, ObjectPoses, PlacedObject, SceneTruth, Stage, monotonic_now_ns,
};
use std::path::Path;

/// Noisy frames rendered ahead and cycled: each frame's noise differs, none costs a render.
const NOISE_VARIANTS: u64 = 4;

/// Frames between resendings of the truth, for subscribers that missed the service's history.
const TRUTH_RESEND_FRAMES: u64 = 30;

/// Renders `scene` (with a D415's noise when `noisy`) until the process is asked to stop.
pub fn run(common: &CommonArgs, scene: &Scene, noisy: bool) -> Result<(), ProcessError> {
    let p = Process::start("sim_camera", common)?;
    let template = crate::frame_header(&p.config.camera);
    let frames = p.ipc.frame_publisher(template.payload_len())?;
    let truths = p.ipc.publisher::<SceneTruth>()?;
    let variants = if noisy { NOISE_VARIANTS } else { 1 };
    // `n` frames of `renderer`, each with its own noise from `first` on.
    let render = |renderer: &Renderer, first: u64, n: u64| -> Vec<Vec<u8>> {
        (first..first + n)
            .map(|k| {
                let noise = if noisy {
                    SensorNoise::d415(p.config.sim.seed.wrapping_mul(31).wrapping_add(k))
                } else {
                    SensorNoise::NONE
                };
                let mut image = vec![0; template.payload_len()];
                renderer.render(&template, &noise, &mut image, None);
                image
            })
            .collect()
    };
    let mut images = render(&Renderer::new(scene), 0, variants);
    let mut poses = p.ipc.subscriber::<ObjectPoses>()?;
    let mut shown: Vec<PlacedObject> = scene.placed();
    // Rendered once since the last move: the noise variants follow when the world is still.
    let mut single = false;
    let mut truth = scene.truth();
    truths.send(truth)?;
    let period = Duration::from_secs_f64(1.0 / p.config.camera.fps);
    p.ready();
    let mut seq = 0;
    while p.ipc.wait(period) {
        // The arm's world moved something: render it where it is now, once a frame while it
        // moves, with every noise variant again once it has stopped.
        let latest = poses.receive_latest()?;
        if let Some(now) = latest.filter(|now| crate::moved(&shown, now.objects())) {
            shown = now.objects().to_vec();
            images = render(&Renderer::with_poses(scene, &shown), seq, 1);
            single = true;
            truth = scene.truth_at(&shown);
            truths.send(truth)?;
        } else if single {
            images = render(&Renderer::with_poses(scene, &shown), seq, variants);
            single = false;
        }
        let image = &images[(seq % images.len() as u64) as usize];
        publish_frame(&frames, template, seq, image)?;
        if seq % TRUTH_RESEND_FRAMES == 0 {
            truths.send(truth)?;
        }
        seq += 1;
    }
    tracing::info!(frames = seq, "stopped");
    Ok(())
}

/// Replays the recording in `dir` in a loop until the process is asked to stop; a frame that
/// cannot be read is reported and skipped.
pub fn replay(common: &CommonArgs, dir: &Path) -> Result<(), ProcessError> {
    let p = Process::start("sim_camera", common)?;
    let recording = Recording::open(dir).map_err(other)?;
    let template = recording.intrinsics.header();
    let c = &p.config.camera;
    if (template.width, template.height) != (c.width_px, c.height_px) {
        return Err(ProcessError::Other(format!(
            "{}: the recording is {}x{}, the camera config {}x{}; set camera.width_px and \
             camera.height_px to the recording's",
            dir.display(),
            template.width,
            template.height,
            c.width_px,
            c.height_px
        )));
    }
    let frames = p.ipc.frame_publisher(template.payload_len())?;
    let period = Duration::from_secs_f64(1.0 / c.fps);
    let mut image = vec![0; template.payload_len()];
    p.ready();
    let (mut seq, mut skipped) = (0, 0u64);
    while p.ipc.wait(period) {
        let k = (seq % recording.frames.len() as u64) as usize;
        seq += 1;
        if let Err(e) = recording.read(k, &mut image) {
            skipped += 1;
            tracing::error!("{e}");
            continue;
        }
        publish_frame(&frames, template, seq - 1, &image)?;
    }
    tracing::info!(frames = seq, skipped, replayed = %dir.display(), "stopped");
    Ok(())
}

/// Sends `image` as frame `seq`, captured and published now.
fn publish_frame(
    frames: &FramePublisher,
    template: CameraFrameHeader,
    seq: u64,
    image: &[u8],
) -> Result<(), ProcessError> {
    let mut header = CameraFrameHeader {
        seq,
        capture_time_ns: monotonic_now_ns(),
        ..template
    };
    header.trail.stamps_ns[Stage::Captured as usize] = header.capture_time_ns;
    header.trail.stamp(Stage::FramePublished);
    frames.send_with(header, |payload| payload.copy_from_slice(image))?;
    Ok(())
}
