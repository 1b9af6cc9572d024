//! What the models see of one object: the colour histogram of its pixels and an image crop, both
//! exactly as the model contract (docs/perception.md, "The ONNX contract") defines them.

use crate::objectness::Cluster;
use shm_types::FrameView;

/// Levels per channel of the colour histogram.
pub const HISTOGRAM_LEVELS: usize = 6;
/// Bins of the colour histogram (levels^3).
pub const HISTOGRAM_BINS: usize = HISTOGRAM_LEVELS * HISTOGRAM_LEVELS * HISTOGRAM_LEVELS;

/// How an object's crop is cut from the image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CropPolicy {
    /// A square of fixed metric side at the object's depth, turned to the mask's major axis, the
    /// pixels of other objects and the table set to zero: size and shape survive the crop.
    AlignedMetric {
        /// Side of the square at the object, m.
        window_m: f64,
    },
    /// The object's box squared up and grown by `margin`, axis-aligned, unmasked (CLIP-style).
    Box {
        /// Growth of the box on each side, as a fraction of its longer side.
        margin: f64,
    },
}

/// Normalised histogram of the object's pixel colours over a `HISTOGRAM_LEVELS`^3 RGB grid;
/// bin index `(r * L + g) * L + b` with each channel quantised `c * L / 256`. Sums to 1.
pub fn color_histogram(
    frame: &FrameView<'_>,
    labels: &[u32],
    cluster: &Cluster,
    out: &mut [f32; HISTOGRAM_BINS],
) {
    out.fill(0.0);
    let rgb = frame.rgb();
    let w = frame.header.width as usize;
    let [u0, v0, u1, v1] = cluster.bbox_px.map(|x| x.max(0.0) as usize);
    let mut n = 0.0f32;
    for v in v0..v1.min(frame.header.height as usize) {
        for u in u0..u1.min(w) {
            let i = v * w + u;
            if labels[i] != cluster.label {
                continue;
            }
            let q = |c: u8| usize::from(c) * HISTOGRAM_LEVELS / 256;
            let bin = (q(rgb[3 * i]) * HISTOGRAM_LEVELS + q(rgb[3 * i + 1])) * HISTOGRAM_LEVELS
                + q(rgb[3 * i + 2]);
            out[bin] += 1.0;
            n += 1.0;
        }
    }
    if n > 0.0 {
        out.iter_mut().for_each(|b| *b /= n);
    }
}

/// Writes the `size` x `size` crop of `cluster` into `out` (channel-first RGB, `3 * size^2`
/// values in [0, 1], not yet normalised), by nearest-pixel sampling.
pub fn crop(
    frame: &FrameView<'_>,
    labels: &[u32],
    cluster: &Cluster,
    policy: CropPolicy,
    fx_px: f64,
    size: usize,
    out: &mut [f32],
) {
    let (w, h) = (frame.header.width as usize, frame.header.height as usize);
    let rgb = frame.rgb();
    let plane = size * size;
    let [cu, cv] = cluster.centre_px;
    let (step_px, angle, centre, masked) = match policy {
        CropPolicy::AlignedMetric { window_m } => {
            let px_per_m = fx_px / cluster.mean_depth_m.max(0.05);
            (
                window_m * px_per_m / size as f64,
                cluster.image_axis_rad,
                [cu, cv],
                true,
            )
        }
        CropPolicy::Box { margin } => {
            let [u0, v0, u1, v1] = cluster.bbox_px;
            let side = (u1 - u0).max(v1 - v0) * (1.0 + 2.0 * margin);
            (
                side / size as f64,
                0.0,
                [(u0 + u1) / 2.0, (v0 + v1) / 2.0],
                false,
            )
        }
    };
    let (s, c) = angle.sin_cos();
    for row in 0..size {
        for col in 0..size {
            let x = (col as f64 + 0.5 - size as f64 / 2.0) * step_px;
            let y = (row as f64 + 0.5 - size as f64 / 2.0) * step_px;
            let u = centre[0] + x * c - y * s;
            let v = centre[1] + x * s + y * c;
            let k = row * size + col;
            let inside = u >= 0.0 && v >= 0.0 && (u as usize) < w && (v as usize) < h;
            let i = if inside {
                v as usize * w + u as usize
            } else {
                usize::MAX
            };
            let keep = inside && (!masked || labels[i] == cluster.label);
            for ch in 0..3 {
                out[ch * plane + k] = if keep {
                    f32::from(rgb[3 * i + ch]) / 255.0
                } else {
                    0.0
                };
            }
        }
    }
}
