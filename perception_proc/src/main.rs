//! The perception process: grounds the latest query on every camera frame.

use clap::Parser;
use core::time::Duration;
use perception_proc::{Segmenter, SegmenterConfig};
use shm_types::process::{CommonArgs, Process, ProcessError, exit_with};
use shm_types::{GroundingResult, Query, Stage};
use std::process::ExitCode;

/// Objectness, attributes and grounding scores per RGB-D frame.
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
    let mut segmenter = Segmenter::new(
        SegmenterConfig::from_config(&p.config),
        camera.width_px,
        camera.height_px,
    );
    let mut query_id = 0;
    let mut published = 0u64;
    p.ready();

    while p.ipc.wait(Duration::from_millis(2)) {
        if let Some(query) = queries.receive_latest()? {
            query_id = query.query_id;
            tracing::info!(query_id, text = query.text.as_str(), "query");
        }
        // Ground only the newest frame: stale frames are worth nothing to the dialogue.
        let Some(frame) = frames.receive()? else {
            continue;
        };
        let mut newest = frame;
        while let Some(f) = frames.receive()? {
            newest = f;
        }
        let Some(view) = newest.view() else { continue };
        groundings.send_with(|g: &mut GroundingResult| {
            g.query_id = query_id;
            g.trail = view.header.trail;
            let found = segmenter.process(&view, g);
            g.trail.stamp(Stage::Perceived);
            if published == 0 {
                tracing::info!(objects = found, frame = view.header.seq, "first grounding");
            }
        })?;
        published += 1;
    }
    tracing::info!(published, frames = %frames.gate(), "stopped");
    Ok(())
}
