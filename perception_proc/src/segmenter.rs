//! Class-agnostic objectness from depth: pixels whose base-frame point stands above the table
//! plane (z = 0 in the base frame) are grouped into objects by 4-connectivity with a 3D gap test,
//! so touching objects at different depths stay apart.

use crate::color::color_distribution;
use igrasp_config::Config;
use shm_types::{
    FrameView, GroundingResult, MAX_OBJECTS, ObjectGrounding, PinholeCamera, Pose, vocabulary,
};

/// Segmentation parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmenterConfig {
    /// Lowest point height above the table that counts as an object, m.
    pub min_height_m: f64,
    /// Highest, m (ignores the robot's own links above the table).
    pub max_height_m: f64,
    /// Largest 3D distance between neighbouring pixels of one object, m.
    pub max_gap_m: f64,
    /// Fewest pixels an object must cover.
    pub min_pixels: usize,
    /// Scale of the location softmax (planner.location_lambda).
    pub location_lambda: f64,
    /// Widest grasp the gripper can take, m.
    pub max_grasp_width_m: f64,
}

impl SegmenterConfig {
    /// Defaults with the location scale of the configuration.
    pub fn from_config(config: &Config) -> Self {
        Self {
            min_height_m: 0.01,
            max_height_m: 0.5,
            max_gap_m: 0.02,
            min_pixels: 60,
            location_lambda: config.planner.location_lambda,
            max_grasp_width_m: shm_types::motion::MAX_GRIPPER_WIDTH_M,
        }
    }
}

/// Running sums of one connected component.
#[derive(Debug, Clone, Copy)]
struct Component {
    pixels: usize,
    uv_sum: [f64; 2],
    uv_min: [f64; 2],
    uv_max: [f64; 2],
    p_min: [f64; 3],
    p_max: [f64; 3],
    rgb_sum: [f64; 3],
}

impl Component {
    const EMPTY: Self = Self {
        pixels: 0,
        uv_sum: [0.0; 2],
        uv_min: [f64::INFINITY; 2],
        uv_max: [f64::NEG_INFINITY; 2],
        p_min: [f64::INFINITY; 3],
        p_max: [f64::NEG_INFINITY; 3],
        rgb_sum: [0.0; 3],
    };

    fn add(&mut self, u: usize, v: usize, p: [f64; 3], rgb: [u8; 3]) {
        self.pixels += 1;
        let uv = [u as f64, v as f64];
        for k in 0..2 {
            self.uv_sum[k] += uv[k] + 0.5;
            self.uv_min[k] = self.uv_min[k].min(uv[k]);
            self.uv_max[k] = self.uv_max[k].max(uv[k] + 1.0);
        }
        for k in 0..3 {
            self.p_min[k] = self.p_min[k].min(p[k]);
            self.p_max[k] = self.p_max[k].max(p[k]);
            self.rgb_sum[k] += f64::from(rgb[k]);
        }
    }
}

/// The segmentation stage. Buffers are sized for the configured image and reused per frame.
#[derive(Debug)]
pub struct Segmenter {
    config: SegmenterConfig,
    /// Base-frame point per pixel, m; NaN where the pixel is not an object candidate.
    points: Vec<[f64; 3]>,
    /// Component per pixel (0: none yet).
    labels: Vec<u32>,
    queue: Vec<u32>,
}

const NONE: u32 = 0;

impl Segmenter {
    /// A segmenter for `width` x `height` frames.
    pub fn new(config: SegmenterConfig, width: u32, height: u32) -> Self {
        let n = width as usize * height as usize;
        Self {
            config,
            points: vec![[f64::NAN; 3]; n],
            labels: vec![NONE; n],
            queue: Vec::with_capacity(n),
        }
    }

    /// Segments `frame` into `out` (objects, image size, frame seq); keeps `out`'s query id,
    /// scores every object 1.0 (no prior) and returns the number of objects found before the
    /// [`MAX_OBJECTS`] cap.
    pub fn process(&mut self, frame: &FrameView<'_>, out: &mut GroundingResult) -> usize {
        let h = frame.header;
        let (w, ht) = (h.width as usize, h.height as usize);
        if self.labels.len() != w * ht {
            *self = Self::new(self.config, h.width, h.height);
        }
        let camera = PinholeCamera::of(h);
        let depth = frame.depth_bytes();
        for v in 0..ht {
            for u in 0..w {
                let i = v * w + u;
                let d = f64::from(u16::from_le_bytes([depth[2 * i], depth[2 * i + 1]]))
                    * h.depth_scale_m;
                let p = camera.back_project(u as f64 + 0.5, v as f64 + 0.5, d);
                let candidate =
                    d > 0.0 && p[2] >= self.config.min_height_m && p[2] <= self.config.max_height_m;
                self.points[i] = if candidate { p } else { [f64::NAN; 3] };
                self.labels[i] = NONE;
            }
        }
        out.n_objects = 0;
        out.frame_seq = h.seq;
        out.image_size_px = [h.width, h.height];
        let rgb = frame.rgb();
        let mut found = 0;
        let mut next_label = 1;
        for seed in 0..w * ht {
            if self.labels[seed] != NONE || self.points[seed][0].is_nan() {
                continue;
            }
            let component = self.grow(seed, next_label, w, ht, rgb);
            next_label += 1;
            if component.pixels < self.config.min_pixels {
                continue;
            }
            found += 1;
            let object = self.describe(&component, found as u64, h.width, h.height);
            out.push(object);
        }
        debug_assert!(out.objects().len() <= MAX_OBJECTS);
        found
    }

    fn grow(&mut self, seed: usize, label: u32, w: usize, h: usize, rgb: &[u8]) -> Component {
        let mut c = Component::EMPTY;
        self.queue.clear();
        self.queue.push(seed as u32);
        self.labels[seed] = label;
        while let Some(i) = self.queue.pop() {
            let i = i as usize;
            let (u, v) = (i % w, i / w);
            c.add(
                u,
                v,
                self.points[i],
                [rgb[3 * i], rgb[3 * i + 1], rgb[3 * i + 2]],
            );
            let neighbours = [
                (u > 0).then(|| i - 1),
                (u + 1 < w).then(|| i + 1),
                (v > 0).then(|| i - w),
                (v + 1 < h).then(|| i + w),
            ];
            for j in neighbours.into_iter().flatten() {
                if self.labels[j] == NONE
                    && !self.points[j][0].is_nan()
                    && distance(self.points[i], self.points[j]) <= self.config.max_gap_m
                {
                    self.labels[j] = label;
                    self.queue.push(j as u32);
                }
            }
        }
        c
    }

    fn describe(&self, c: &Component, id: u64, width: u32, height: u32) -> ObjectGrounding {
        let n = c.pixels as f64;
        let centre_px = [c.uv_sum[0] / n, c.uv_sum[1] / n];
        // The object stands on the table: its box spans z = 0 to the highest visible point.
        let top = c.p_max[2];
        let centroid = [
            (c.p_min[0] + c.p_max[0]) / 2.0,
            (c.p_min[1] + c.p_max[1]) / 2.0,
            top / 2.0,
        ];
        let extent = [c.p_max[0] - c.p_min[0], c.p_max[1] - c.p_min[1], top];
        // Close the fingers across the narrower horizontal side; TCP z axis points down.
        let yaw: f64 = if extent[0] < extent[1] {
            std::f64::consts::FRAC_PI_2
        } else {
            0.0
        };
        let grasp_in_base = Pose {
            translation_m: [centroid[0], centroid[1], (top - 0.03).max(top / 2.0)],
            rotation_xyzw: [(yaw / 2.0).cos(), (yaw / 2.0).sin(), 0.0, 0.0],
        };
        let narrow = extent[0].min(extent[1]);
        ObjectGrounding {
            id,
            bbox_px: [c.uv_min[0], c.uv_min[1], c.uv_max[0], c.uv_max[1]],
            centre_px,
            centroid_in_base_m: centroid,
            extent_m: extent,
            grasp_in_base,
            grasp_width_m: narrow.min(self.config.max_grasp_width_m),
            target_score: 1.0,
            color_prob: color_distribution(c.rgb_sum.map(|s| s / n)),
            location_prob: vocabulary::location_distribution(
                centre_px[0] / f64::from(width),
                centre_px[1] / f64::from(height),
                self.config.location_lambda,
            ),
        }
    }
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use shm_types::{COLORS, Validate};
    use sim::Scene;

    #[test]
    fn finds_every_object_of_the_default_scene_with_its_colour_and_position() {
        let config = Config::defaults().unwrap();
        let scene = Scene::default_scene().unwrap();
        let header = sim::frame_header(&config.camera);
        let mut payload = vec![0; header.payload_len()];
        sim::render(&scene, &header, &mut payload);
        let frame = FrameView::new(&header, &payload).unwrap();
        let mut segmenter = Segmenter::new(
            SegmenterConfig::from_config(&config),
            header.width,
            header.height,
        );
        let mut out = GroundingResult::default();
        assert_eq!(segmenter.process(&frame, &mut out), scene.objects.len());
        assert!(out.validate().is_ok());
        for object in &scene.objects {
            let truth = object.centre();
            let found = out
                .objects()
                .iter()
                .find(|o| {
                    (o.centroid_in_base_m[0] - f64::from(truth.x)).abs() < 0.03
                        && (o.centroid_in_base_m[1] - f64::from(truth.y)).abs() < 0.03
                })
                .unwrap_or_else(|| panic!("{} {} not found", object.color, object.name));
            let best = (0..COLORS.len())
                .max_by(|&a, &b| found.color_prob[a].total_cmp(&found.color_prob[b]))
                .unwrap();
            assert_eq!(COLORS[best], object.color, "{}", object.name);
            assert!(
                (found.extent_m[2] - f64::from(object.size_m[2])).abs() < 0.01,
                "{} height",
                object.name
            );
            assert!(found.grasp_width_m <= 0.08);
        }
    }
}
