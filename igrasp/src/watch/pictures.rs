//! The pictures of a run, what a person wants to look at afterwards: the camera image with the
//! candidates' boxes, their target scores and the pointed and grasped objects
//! (`camera.svg`, the frame embedded as PNG); the belief over the candidates after every answer,
//! bars over time like the paper's Fig. 5 (`belief.svg`); the arm's joint trajectory
//! (`joints.svg`); and the verdict (`verdict.txt`). Built with the `rerun` feature, also a
//! rerun recording of the run (`recording.rrd`, [`crate::watch::recording`]).

use crate::watch::seen::Seen;
use base64::Engine;
use igrasp_config::Config;
use plotters::prelude::*;
use shm_types::{DialogueEventKind, MotionKind};
use std::fmt::Write as _;
use std::path::Path;

/// Why a picture could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PictureError {
    /// Writing a file.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Encoding or drawing.
    #[error("{0}")]
    Draw(String),
    /// Writing the rerun recording.
    #[cfg(feature = "rerun")]
    #[error("{file}: {source}")]
    Recording {
        /// The file.
        file: String,
        /// What went wrong.
        source: crate::watch::recording::RecordingError,
    },
}

fn draw_err(e: impl std::fmt::Display) -> PictureError {
    PictureError::Draw(e.to_string())
}

fn write_file(file: &Path, bytes: &[u8]) -> Result<(), PictureError> {
    std::fs::write(file, bytes).map_err(|source| PictureError::Io {
        file: file.display().to_string(),
        source,
    })
}

/// Writes every picture of `seen` into `dir` (created if missing).
pub fn write(dir: &Path, seen: &Seen, config: &Config) -> Result<(), PictureError> {
    std::fs::create_dir_all(dir).map_err(|source| PictureError::Io {
        file: dir.display().to_string(),
        source,
    })?;
    camera(&dir.join("camera.svg"), seen)?;
    beliefs(&dir.join("belief.svg"), seen)?;
    joints(&dir.join("joints.svg"), seen, config)?;
    write_file(
        &dir.join("verdict.txt"),
        format!("{}\n", seen.verdict()).as_bytes(),
    )?;
    #[cfg(feature = "rerun")]
    {
        let file = dir.join("recording.rrd");
        crate::watch::recording::write(&file, seen).map_err(|source| PictureError::Recording {
            file: file.display().to_string(),
            source,
        })?;
    }
    Ok(())
}

/// The colour image of `payload` (RGB8 rows first) as PNG bytes.
fn png_of(width: u32, height: u32, payload: &[u8]) -> Result<Vec<u8>, PictureError> {
    let rgb = payload
        .get(..(width * height * 3) as usize)
        .ok_or_else(|| PictureError::Draw("the frame is shorter than its image".into()))?;
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(draw_err)?;
    writer.write_image_data(rgb).map_err(draw_err)?;
    writer.finish().map_err(draw_err)?;
    Ok(out)
}

/// Which objects the robot pointed at and grasped, by perception id.
fn acted_on(seen: &Seen) -> (Vec<u64>, Option<u64>) {
    let pointed = seen
        .motions
        .iter()
        .filter(|m| m.kind == MotionKind::PointAt as u8)
        .map(|m| m.object_id)
        .collect();
    let grasped = seen
        .motions
        .iter()
        .rev()
        .find(|m| m.kind == MotionKind::Grasp as u8)
        .map(|m| m.object_id);
    (pointed, grasped)
}

/// The camera frame with a box per candidate: its index, colour and target score; orange when
/// the robot pointed at it, green (thick) for the one it grasped.
fn camera(file: &Path, seen: &Seen) -> Result<(), PictureError> {
    let Some((header, payload)) = &seen.frame else {
        return write_file(file, b"<svg xmlns=\"http://www.w3.org/2000/svg\"/>\n");
    };
    let (w, h) = (header.width, header.height);
    let image = base64::engine::general_purpose::STANDARD.encode(png_of(w, h, payload)?);
    let (pointed, grasped) = acted_on(seen);
    let query = seen.asked();
    let mut svg = String::new();
    let _ = write!(
        svg,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{}\" font-family=\"sans-serif\">\n\
         <image x=\"0\" y=\"0\" width=\"{w}\" height=\"{h}\" href=\"data:image/png;base64,{image}\"/>\n",
        h + 28
    );
    if let Some(g) = &seen.grounding {
        for (k, o) in g.objects().iter().enumerate() {
            let [u0, v0, u1, v1] = o.bbox_px;
            let (stroke, width) = if Some(o.id) == grasped {
                ("#20c020", 4)
            } else if pointed.contains(&o.id) {
                ("#ff9900", 3)
            } else {
                ("#ffffff", 1)
            };
            let _ = write!(
                svg,
                "<rect x=\"{u0:.0}\" y=\"{v0:.0}\" width=\"{:.0}\" height=\"{:.0}\" fill=\"none\" stroke=\"{stroke}\" stroke-width=\"{width}\"/>\n\
                 <text x=\"{u0:.0}\" y=\"{:.0}\" font-size=\"12\" fill=\"{stroke}\" stroke=\"black\" stroke-width=\"0.3\">{} s={:.2}</text>\n",
                u1 - u0,
                v1 - v0,
                (v0 - 3.0).max(11.0),
                seen.candidate_label(k),
                o.target_score
            );
        }
    }
    let _ = write!(
        svg,
        "<text x=\"6\" y=\"{}\" font-size=\"14\">\"{}\": boxes white, pointed at orange, grasped green; s = target score</text>\n</svg>\n",
        h + 19,
        xml_escape(query)
    );
    write_file(file, svg.as_bytes())
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// One panel per belief: the initial one, and after every answer, re-grounding or failed grasp.
fn beliefs(file: &Path, seen: &Seen) -> Result<(), PictureError> {
    let panels: Vec<(String, &[f64])> = seen
        .events
        .iter()
        .filter_map(|e| {
            let title = match e.kind().ok()? {
                DialogueEventKind::Started => "initial belief (grounding)".to_owned(),
                DialogueEventKind::Heard => format!("after \"{}\"", e.text.as_str()),
                DialogueEventKind::Regrounded => "after grounding the new description".into(),
                DialogueEventKind::GraspFailed => "after a failed grasp".into(),
                _ => return None,
            };
            Some((title, e.belief()))
        })
        .collect();
    let n = panels.len().max(1);
    let root = SVGBackend::new(file, (720, 170 * n as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(draw_err)?;
    // The candidate standing where the world's target stands.
    let target = seen
        .truth
        .as_ref()
        .and_then(|t| seen.candidate_near(t.target_object()?.position_in_base_m));
    for (area, (title, b)) in root.split_evenly((n, 1)).iter().zip(&panels) {
        let mut chart = ChartBuilder::on(area)
            .caption(title, ("sans-serif", 14))
            .margin(6)
            .x_label_area_size(22)
            .y_label_area_size(36)
            .build_cartesian_2d((0..b.len()).into_segmented(), 0.0f64..1.0)
            .map_err(draw_err)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_label_formatter(&|v| match v {
                SegmentValue::CenterOf(k) if *k < b.len() => seen.candidate_label(*k),
                _ => String::new(),
            })
            .y_labels(3)
            .draw()
            .map_err(draw_err)?;
        chart
            .draw_series(b.iter().enumerate().map(|(k, &p)| {
                let colour = if Some(k) == target { GREEN } else { BLUE };
                let mut bar = Rectangle::new(
                    [
                        (SegmentValue::Exact(k), 0.0),
                        (SegmentValue::Exact(k + 1), p),
                    ],
                    colour.mix(0.7).filled(),
                );
                bar.set_margin(0, 0, 4, 4);
                bar
            }))
            .map_err(draw_err)?;
    }
    root.present().map_err(draw_err)
}

/// The measured joint angles over the run, one line per joint.
fn joints(file: &Path, seen: &Seen, config: &Config) -> Result<(), PictureError> {
    let root = SVGBackend::new(file, (900, 420)).into_drawing_area();
    root.fill(&WHITE).map_err(draw_err)?;
    // Robot time: the arm's cycles, 1 ms each, whatever the arm's clock.
    let t0 = seen.joints.first().map_or(0, |j| j.arm_seq);
    let t_end = seen
        .joints
        .last()
        .map_or(1.0, |j| (j.arm_seq.saturating_sub(t0)) as f64 * 1e-3)
        .max(1e-3);
    let (lo, hi) = config
        .robot
        .q_min_rad
        .iter()
        .zip(&config.robot.q_max_rad)
        .fold((0.0f64, 0.0f64), |(l, h), (a, b)| (l.min(*a), h.max(*b)));
    let mut chart = ChartBuilder::on(&root)
        .caption("measured joint angles", ("sans-serif", 16))
        .margin(10)
        .x_label_area_size(36)
        .y_label_area_size(48)
        .build_cartesian_2d(0.0..t_end, lo..hi)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc("robot time, s (arm cycles)")
        .y_desc("q, rad")
        .draw()
        .map_err(draw_err)?;
    for j in 0..7 {
        let colour = Palette99::pick(j);
        chart
            .draw_series(LineSeries::new(
                seen.joints
                    .iter()
                    .map(|s| ((s.arm_seq.saturating_sub(t0)) as f64 * 1e-3, s.q_rad[j])),
                colour.stroke_width(2),
            ))
            .map_err(draw_err)?
            .label(format!("q{}", j + 1))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], colour.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(draw_err)?;
    root.present().map_err(draw_err)
}
