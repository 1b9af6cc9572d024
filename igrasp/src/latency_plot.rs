//! The state -> command latency histogram of a hardware-in-the-loop run as an SVG picture: one
//! bar per 10 us bucket, both axes on a log scale so the body and the millisecond tail a
//! real-time PC cares about both show.

use plotters::prelude::*;
use serde_json::Value;
use std::path::Path;

/// Why the picture could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The report has no histogram.
    #[error("the report has no latency_histogram_10us")]
    NoHistogram,
    /// plotters failed.
    #[error("drawing: {0}")]
    Draw(String),
}

fn draw_err(e: impl std::fmt::Display) -> PlotError {
    PlotError::Draw(e.to_string())
}

/// Writes the histogram of `report` (an `igrasp hil` JSON object) to `file`.
pub fn write_svg(file: &Path, report: &Value) -> Result<(), PlotError> {
    let buckets: Vec<(u64, u64)> = report["latency_histogram_10us"]
        .as_array()
        .ok_or(PlotError::NoHistogram)?
        .iter()
        .filter_map(|b| Some((b.get(0)?.as_u64()?, b.get(1)?.as_u64()?)))
        .collect();
    if buckets.is_empty() {
        return Err(PlotError::NoHistogram);
    }
    let max_us = buckets
        .iter()
        .map(|b| b.0 + 10)
        .max()
        .unwrap_or(10)
        .max(100);
    let max_count = buckets.iter().map(|b| b.1).max().unwrap_or(1).max(1);
    let root = SVGBackend::new(file, (900, 420)).into_drawing_area();
    root.fill(&WHITE).map_err(draw_err)?;
    let title = format!(
        "state -> command at the arm: p50 {:.0} us, p99 {:.0} us, max {:.0} us ({} cycles, {}{})",
        report["latency_us_p50"].as_f64().unwrap_or(f64::NAN),
        report["latency_us_p99"].as_f64().unwrap_or(f64::NAN),
        report["latency_us_max"].as_f64().unwrap_or(f64::NAN),
        report["cycles"].as_u64().unwrap_or(0),
        report["clock"].as_str().unwrap_or("?"),
        if report["cpu_hog"].as_bool() == Some(true) {
            ", CPU hog"
        } else {
            ""
        },
    );
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 16))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        // The count axis starts below 1 so a bucket of one cycle (the tail) still shows.
        .build_cartesian_2d(
            (1.0f64..max_us as f64).log_scale(),
            (0.5f64..max_count as f64 * 2.0).log_scale(),
        )
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc("latency, us (10 us buckets, log scale)")
        .y_desc("cycles")
        .draw()
        .map_err(draw_err)?;
    chart
        .draw_series(buckets.iter().map(|&(start, n)| {
            Rectangle::new(
                [
                    (start.max(1) as f64, 0.5),
                    ((start + 10) as f64, n.max(1) as f64),
                ],
                BLUE.mix(0.7).filled(),
            )
        }))
        .map_err(draw_err)?;
    root.present().map_err(draw_err)?;
    Ok(())
}
