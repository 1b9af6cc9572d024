//! The perception process: grounds the latest query on the newest camera frame, and re-grounds
//! the latest frame the moment a new query arrives.

use clap::Parser;
use core::time::Duration;
use node::process::{CommonArgs, Process, ProcessError, exit_with};
use perception_proc::Perception;
use perception_proc::frame_refusals::FrameRefusals;
use shm_types::{GroundingResult, Query, Stage};
use std::process::ExitCode;

/// Objectness, attributes, grounding scores and grasp poses per RGB-D frame.
#[derive(Parser)]
#[command(version)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
}

fn main() -> ExitCode {
    exit_with(run(&Args::parse()))
}

fn run(args: &Args) -> Result<(), ProcessError> {
    let p = Process::start("perception", &args.common)?;
    let camera = &p.config.camera;
    let mut frames = p.ipc.frame_subscriber(shm_types::frame_payload_len(
        camera.width_px,
        camera.height_px,
    ))?;
    let mut queries = p.ipc.subscriber::<Query>()?;
    let groundings = p.ipc.publisher::<GroundingResult>()?;
    let mut perception =
        Perception::from_config(&p.config).map_err(|e| ProcessError::Other(e.to_string()))?;
    let mut query = Query::default();
    let (mut published, mut failed) = (0u64, 0u64);
    let mut refused = FrameRefusals::default();
    p.ready();

    while p.ipc.wait(Duration::from_millis(2)) {
        if let Some(q) = queries.receive_latest()? {
            tracing::info!(query_id = q.query_id, text = q.text.as_str(), "query");
            query = q;
            // A new request is grounded on the frame already seen, without waiting.
            // Before the first frame there is nothing to ground: the next frame answers.
            if perception.has_frame() {
                groundings.send_with(|g: &mut GroundingResult| {
                    // The trail is the request's: it times query to grounding.
                    g.query_id = query.query_id;
                    g.query_revision = query.revision;
                    g.trail = query.trail;
                    if let Err(e) = perception.reground(query.text.as_str(), g) {
                        g.n_objects = 0;
                        tracing::error!("{e}");
                    }
                    g.trail.stamp(Stage::Perceived);
                })?;
            }
        }
        // Ground only the newest frame: stale frames are worth nothing to the dialogue.
        let Some(mut newest) = frames.receive()? else {
            continue;
        };
        while let Some(f) = frames.receive()? {
            newest = f;
        }
        let Some(view) = newest.view() else { continue };
        if let Some(why) = perception.refuses(view.header) {
            // Placed with the wrong camera pose, its objects would mislead the arm.
            refused
                .refused(&why)
                .map_err(|e| ProcessError::Other(e.to_string()))?;
            if refused.total().is_power_of_two() {
                tracing::error!(refused = refused.total(), "frame refused: {why}");
            }
            continue;
        }
        refused.accepted();
        groundings.send_with(|g: &mut GroundingResult| {
            g.query_id = query.query_id;
            g.query_revision = query.revision;
            g.trail = view.header.trail;
            match perception.process(&view, query.text.as_str(), g) {
                Ok(()) => published += 1,
                Err(e) => {
                    // A model that fails on one frame is reported; the next frame is served.
                    failed += 1;
                    g.n_objects = 0;
                    tracing::error!(frame = view.header.seq, "{e}");
                }
            }
            g.trail.stamp(Stage::Perceived);
            if published == 1 {
                tracing::info!(objects = g.n_objects, frame = view.header.seq, times = ?perception.times(), "first grounding");
            }
        })?;
    }
    tracing::info!(published, failed, refused = refused.total(), frames = %frames.gate(), "stopped");
    Ok(())
}
