//! Recorded RGB-D frames in the folder layout common RGB-D datasets use:
//!
//! ```text
//! <dir>/intrinsics.json    {"width": 640, "height": 480, "fx": .., "fy": .., "cx": .., "cy": ..,
//!                           "depth_scale_m": 0.001,
//!                           "camera_in_base": {"translation_m": [..], "rotation_xyzw": [..]}}
//! <dir>/rgb/000000.png     8-bit RGB
//! <dir>/depth/000000.png   16-bit grey, depth along the optical axis in units of depth_scale_m
//!                          (0: no depth)
//! ```
//!
//! Frames pair by file name and replay in name order, so users run perception on their own
//! captures.

use serde::{Deserialize, Serialize};
use shm_types::{CameraFrameHeader, Intrinsics, Pose};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// Why a recording was refused.
pub type RecordingError = crate::FileError;

/// `intrinsics.json`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecordingIntrinsics {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Focal length along u, pixels.
    pub fx: f64,
    /// Focal length along v, pixels.
    pub fy: f64,
    /// Principal point u, pixels.
    pub cx: f64,
    /// Principal point v, pixels.
    pub cy: f64,
    /// Metres per depth unit, m.
    pub depth_scale_m: f64,
    /// Pose of the camera's optical frame in the robot base frame.
    pub camera_in_base: RecordedPose,
}

/// A pose in `intrinsics.json`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecordedPose {
    /// Translation, m.
    pub translation_m: [f64; 3],
    /// Unit quaternion (x, y, z, w).
    pub rotation_xyzw: [f64; 4],
}

impl RecordingIntrinsics {
    /// The frame header these intrinsics describe (seq and stamps zero).
    pub fn header(&self) -> CameraFrameHeader {
        CameraFrameHeader {
            width: self.width,
            height: self.height,
            intrinsics: Intrinsics {
                fx: self.fx,
                fy: self.fy,
                cx: self.cx,
                cy: self.cy,
            },
            depth_scale_m: self.depth_scale_m,
            camera_in_base: Pose {
                translation_m: self.camera_in_base.translation_m,
                rotation_xyzw: self.camera_in_base.rotation_xyzw,
            },
            ..Default::default()
        }
    }

    /// The intrinsics of `header`.
    pub fn of(header: &CameraFrameHeader) -> Self {
        let k = header.intrinsics;
        Self {
            width: header.width,
            height: header.height,
            fx: k.fx,
            fy: k.fy,
            cx: k.cx,
            cy: k.cy,
            depth_scale_m: header.depth_scale_m,
            camera_in_base: RecordedPose {
                translation_m: header.camera_in_base.translation_m,
                rotation_xyzw: header.camera_in_base.rotation_xyzw,
            },
        }
    }
}

/// A folder of recorded frames.
#[derive(Debug, Clone)]
pub struct Recording {
    /// The folder.
    pub dir: PathBuf,
    /// Its intrinsics.
    pub intrinsics: RecordingIntrinsics,
    /// Frame names (file stems present in both `rgb/` and `depth/`), in order.
    pub frames: Vec<String>,
}

impl Recording {
    /// Opens the recording in `dir`; checks the intrinsics and that frames exist.
    pub fn open(dir: &Path) -> Result<Self, RecordingError> {
        let file = dir.join("intrinsics.json");
        let text = std::fs::read_to_string(&file).map_err(RecordingError::io(&file))?;
        let invalid = |file: &Path, message: String| RecordingError::invalid(file, message);
        let intrinsics: RecordingIntrinsics =
            serde_json::from_str(&text).map_err(|e| invalid(&file, e.to_string()))?;
        let header = intrinsics.header();
        shm_types::Validate::validate(&header).map_err(|e| invalid(&file, e.to_string()))?;
        let names = |sub: &str| -> Result<Vec<String>, RecordingError> {
            let d = dir.join(sub);
            let read = std::fs::read_dir(&d).map_err(RecordingError::io(&d))?;
            let mut out: Vec<String> = read
                .filter_map(|e| e.ok())
                .filter_map(|e| {
                    let p = e.path();
                    (p.extension()? == "png").then(|| p.file_stem()?.to_str().map(str::to_owned))?
                })
                .collect();
            out.sort();
            Ok(out)
        };
        let depth = names("depth")?;
        let frames: Vec<String> = names("rgb")?
            .into_iter()
            .filter(|n| depth.contains(n))
            .collect();
        if frames.is_empty() {
            return Err(invalid(
                dir,
                "no frame has both rgb/<name>.png and depth/<name>.png".into(),
            ));
        }
        Ok(Self {
            dir: dir.to_path_buf(),
            intrinsics,
            frames,
        })
    }

    /// Reads frame `index` into `payload` (`header().payload_len()` bytes).
    pub fn read(&self, index: usize, payload: &mut [u8]) -> Result<(), RecordingError> {
        let name = &self.frames[index % self.frames.len()];
        let (w, h) = (self.intrinsics.width, self.intrinsics.height);
        let n = w as usize * h as usize;
        let (rgb, depth) = payload.split_at_mut(n * 3);
        let rgb_file = self.dir.join("rgb").join(format!("{name}.png"));
        let image = read_png(&rgb_file, w, h, png::ColorType::Rgb, png::BitDepth::Eight)?;
        rgb.copy_from_slice(&image);
        let depth_file = self.dir.join("depth").join(format!("{name}.png"));
        let image = read_png(
            &depth_file,
            w,
            h,
            png::ColorType::Grayscale,
            png::BitDepth::Sixteen,
        )?;
        // PNG stores 16-bit samples big-endian; frames carry them little-endian.
        for (i, d) in image.chunks_exact(2).enumerate() {
            depth[2 * i..2 * i + 2]
                .copy_from_slice(&u16::from_be_bytes([d[0], d[1]]).to_le_bytes());
        }
        Ok(())
    }
}

fn read_png(
    file: &Path,
    w: u32,
    h: u32,
    color: png::ColorType,
    depth: png::BitDepth,
) -> Result<Vec<u8>, RecordingError> {
    let invalid = |message: String| RecordingError::invalid(file, message);
    let f = File::open(file).map_err(RecordingError::io(file))?;
    let mut decoder = png::Decoder::new(std::io::BufReader::new(f));
    decoder.set_transformations(png::Transformations::IDENTITY);
    let mut reader = decoder.read_info().map_err(|e| invalid(e.to_string()))?;
    let info = reader.info();
    if info.width != w || info.height != h || info.color_type != color || info.bit_depth != depth {
        return Err(invalid(format!(
            "is {}x{} {:?} {:?}; intrinsics.json wants {w}x{h} {color:?} {depth:?}",
            info.width, info.height, info.color_type, info.bit_depth
        )));
    }
    let mut buf = vec![0; reader.output_buffer_size().unwrap_or(0)];
    let frame = reader
        .next_frame(&mut buf)
        .map_err(|e| invalid(e.to_string()))?;
    buf.truncate(frame.buffer_size());
    Ok(buf)
}

/// Writes one frame (`payload` of `header`) as `<dir>/rgb/<name>.png` and
/// `<dir>/depth/<name>.png`, and `<dir>/intrinsics.json`.
pub fn write_frame(
    dir: &Path,
    name: &str,
    header: &CameraFrameHeader,
    payload: &[u8],
) -> Result<(), RecordingError> {
    for sub in ["rgb", "depth"] {
        std::fs::create_dir_all(dir.join(sub)).map_err(RecordingError::io(&dir.join(sub)))?;
    }
    let file = dir.join("intrinsics.json");
    let json = serde_json::to_string_pretty(&RecordingIntrinsics::of(header))
        .map_err(|e| RecordingError::invalid(&file, e.to_string()))?;
    std::fs::write(&file, json).map_err(RecordingError::io(&file))?;
    let n = header.width as usize * header.height as usize;
    let (rgb, depth) = payload.split_at(n * 3);
    let big_endian: Vec<u8> = depth
        .chunks_exact(2)
        .flat_map(|d| u16::from_le_bytes([d[0], d[1]]).to_be_bytes())
        .collect();
    for (sub, data, color, bits) in [
        ("rgb", rgb, png::ColorType::Rgb, png::BitDepth::Eight),
        (
            "depth",
            &big_endian[..],
            png::ColorType::Grayscale,
            png::BitDepth::Sixteen,
        ),
    ] {
        let file = dir.join(sub).join(format!("{name}.png"));
        let f = File::create(&file).map_err(RecordingError::io(&file))?;
        let mut encoder = png::Encoder::new(BufWriter::new(f), header.width, header.height);
        encoder.set_color(color);
        encoder.set_depth(bits);
        let png_error = |e: png::EncodingError| RecordingError::invalid(&file, e.to_string());
        let mut writer = encoder.write_header().map_err(png_error)?;
        writer.write_image_data(data).map_err(png_error)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Scene, render};

    #[test]
    fn a_written_frame_reads_back_bit_for_bit() {
        let scene = Scene::default_scene().unwrap();
        let header = crate::frame_header(&igrasp_config::Config::defaults().unwrap().camera);
        let mut payload = vec![0; header.payload_len()];
        render(&scene, &header, &mut payload);
        let dir = std::env::temp_dir().join(format!("igrasp_rec_{}", std::process::id()));
        write_frame(&dir, "000000", &header, &payload).unwrap();
        let rec = Recording::open(&dir).unwrap();
        assert_eq!(rec.frames, vec!["000000"]);
        assert_eq!(rec.intrinsics.header(), header);
        let mut back = vec![0; header.payload_len()];
        rec.read(0, &mut back).unwrap();
        assert!(back == payload);
        // A depth image of the wrong size is named.
        std::fs::copy(dir.join("rgb/000000.png"), dir.join("depth/000000.png")).unwrap();
        let e = rec.read(0, &mut back).unwrap_err().to_string();
        assert!(
            e.contains("depth/000000.png") && e.contains("Grayscale"),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
