//! Class-agnostic objectness from depth, so unknown objects are found too: the table plane is
//! fitted ([`PlaneFit`]), the pixels whose point stands on it are grouped by 4-connectivity with a
//! 3D gap test (touching objects at different depths stay apart), and small groups are dropped.

mod footprint;
mod fragments;

use crate::plane::{PlaneFit, TablePlane};
use glam::DVec3;
use igrasp_config::PerceptionConfig;
use shm_types::{FrameView, PinholeCamera, Pose};

/// Share of `min_height_m` down to which an object grows once started.
const HYSTERESIS: f64 = 0.5;

/// Largest tilt of the table plane from level, rad (25 degrees).
pub const MAX_TABLE_TILT_RAD: f64 = 0.436_332_312_998_582_4;

/// Most clusters kept per frame (the largest).
pub const MAX_CLUSTERS: usize = 64;

/// Objectness parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectnessConfig {
    /// Table plane fit.
    pub plane: PlaneFit,
    /// Lowest height above the plane that counts as an object, m.
    pub min_height_m: f64,
    /// Highest, m.
    pub max_height_m: f64,
    /// Largest 3D distance between neighbouring pixels of one object, m.
    pub max_gap_m: f64,
    /// Fewest pixels an object covers.
    pub min_pixels: usize,
}

impl ObjectnessConfig {
    /// From the `[perception]` section.
    pub fn from_config(c: &PerceptionConfig) -> Self {
        Self {
            plane: PlaneFit {
                inlier_m: c.plane_inlier_m,
                iterations: c.plane_iterations,
                min_support: 0.15,
                max_tilt_rad: MAX_TABLE_TILT_RAD,
            },
            min_height_m: c.min_height_m,
            max_height_m: c.max_height_m,
            max_gap_m: c.max_gap_m,
            min_pixels: c.min_pixels as usize,
        }
    }
}

/// One object found: its pixels are those of `label` in [`Objectness::labels`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cluster {
    /// Its value in the label image (1-based).
    pub label: u32,
    /// Pixels covered.
    pub pixels: usize,
    /// 2D box (u_min, v_min, u_max, v_max), pixels.
    pub bbox_px: [f64; 4],
    /// Mean pixel position (u, v), pixels.
    pub centre_px: [f64; 2],
    /// Direction of the mask's major axis in the image, rad from +u towards +v.
    pub image_axis_rad: f64,
    /// Mean depth of the pixels (optical z), m.
    pub mean_depth_m: f64,
    /// Centre of the oriented box (footprint centre, half height), base frame, m.
    pub centroid_in_base_m: [f64; 3],
    /// Oriented box sides: along the major footprint axis, across it, and height above the
    /// table, m.
    pub extent_m: [f64; 3],
    /// Unit major footprint axis, base frame (in the table plane).
    pub major_axis_in_base: [f64; 3],
    /// Highest point above the table plane, base frame, m.
    pub top_in_base_m: [f64; 3],
    /// Mean colour of the pixels, 8-bit RGB.
    pub mean_rgb: [f64; 3],
}

impl Cluster {
    /// Direction of the major footprint axis: rotation about the base z axis from base x, rad,
    /// in (-pi, pi].
    pub fn yaw_rad(&self) -> f64 {
        let a = self.major_axis_in_base;
        a[1].atan2(a[0])
    }
}

pub use shm_types::axis_angle_rad;

/// The objectness stage. Buffers are sized for the frame and reused.
#[derive(Debug)]
pub struct Objectness {
    config: ObjectnessConfig,
    /// Base-frame point per pixel, m; NaN without depth.
    points: Vec<DVec3>,
    /// Height above the plane per pixel, m; NaN without depth.
    heights: Vec<f64>,
    /// Cluster label per pixel (0: none).
    labels: Vec<u32>,
    samples: Vec<DVec3>,
    queue: Vec<u32>,
    members: Vec<u32>,
    along: Vec<f64>,
    across: Vec<f64>,
    member_heights: Vec<f64>,
    /// Per label: whether its cluster was kept.
    kept: Vec<bool>,
    clusters: Vec<Cluster>,
    plane: Option<TablePlane>,
    /// Camera position and optical axis of the last frame, base frame.
    eye: DVec3,
    optical_axis: DVec3,
}

impl Objectness {
    /// A stage for `config`.
    pub fn new(config: ObjectnessConfig) -> Self {
        Self {
            config,
            points: Vec::new(),
            heights: Vec::new(),
            labels: Vec::new(),
            samples: Vec::new(),
            queue: Vec::new(),
            members: Vec::new(),
            along: Vec::new(),
            across: Vec::new(),
            member_heights: Vec::new(),
            kept: Vec::new(),
            clusters: Vec::with_capacity(MAX_CLUSTERS),
            plane: None,
            eye: DVec3::ZERO,
            optical_axis: DVec3::Z,
        }
    }

    /// The label image of the last frame (row-major; 0: no object).
    pub fn labels(&self) -> &[u32] {
        &self.labels
    }

    /// The table plane of the last frame.
    pub fn plane(&self) -> Option<TablePlane> {
        self.plane
    }

    /// The clusters of the last frame, largest first.
    pub fn clusters(&self) -> &[Cluster] {
        &self.clusters
    }

    /// Finds the objects of `frame` seen from `camera_in_base` (base frame); `[]` when no table
    /// plane is seen (all depth missing, say).
    pub fn process(&mut self, frame: &FrameView<'_>, camera_in_base: &Pose) -> &[Cluster] {
        let h = frame.header;
        let (w, ht) = (h.width as usize, h.height as usize);
        let n = w * ht;
        self.points.resize(n, DVec3::NAN);
        self.heights.resize(n, f64::NAN);
        self.labels.clear();
        self.labels.resize(n, 0);
        self.clusters.clear();
        let camera = PinholeCamera {
            intrinsics: h.intrinsics,
            camera_in_base: *camera_in_base,
        };
        let depth = frame.depth_bytes();
        self.samples.clear();
        // The ray through pixel (u, v) is x R e_x + y R e_y + R e_z with x, y the normalised
        // image coordinates: two axis images make back-projection a few multiply-adds a pixel.
        let pose = &camera.camera_in_base;
        let (rx, ry, rz) = (
            DVec3::from(pose.rotate([1.0, 0.0, 0.0])),
            DVec3::from(pose.rotate([0.0, 1.0, 0.0])),
            DVec3::from(pose.rotate([0.0, 0.0, 1.0])),
        );
        let origin = DVec3::from(pose.translation_m);
        let k = h.intrinsics;
        for v in 0..ht {
            let row = rz + ry * ((v as f64 + 0.5 - k.cy) / k.fy);
            for u in 0..w {
                let i = v * w + u;
                let d = f64::from(u16::from_le_bytes([depth[2 * i], depth[2 * i + 1]]))
                    * h.depth_scale_m;
                self.points[i] = if d > 0.0 {
                    origin + (row + rx * ((u as f64 + 0.5 - k.cx) / k.fx)) * d
                } else {
                    DVec3::NAN
                };
                if d > 0.0 && u % 4 == 0 && v % 4 == 0 {
                    self.samples.push(self.points[i]);
                }
            }
        }
        self.eye = DVec3::from(camera.camera_in_base.translation_m);
        self.optical_axis = DVec3::from(camera.camera_in_base.rotate([0.0, 0.0, 1.0]));
        self.plane = self.config.plane.fit(&self.samples, self.eye);
        let Some(plane) = self.plane else {
            return &self.clusters;
        };
        // Hysteresis: an object starts at min_height but grows down to half of it, so depth
        // noise on a thin object (a spoon's handle) does not cut it in pieces.
        let (lo, hi) = (
            HYSTERESIS * self.config.min_height_m,
            self.config.max_height_m,
        );
        for (hgt, p) in self.heights.iter_mut().zip(&self.points) {
            let z = plane.height(*p);
            *hgt = if z >= lo && z <= hi { z } else { f64::NAN };
        }
        let mut next = 1;
        for seed in 0..n {
            if self.labels[seed] != 0
                || self.heights[seed].is_nan()
                || self.heights[seed] < self.config.min_height_m
            {
                continue;
            }
            self.grow(seed, next, w, ht);
            if self.members.len() < self.config.min_pixels {
                for &i in &self.members {
                    self.labels[i as usize] = u32::MAX;
                }
                continue;
            }
            let moments = self.moments(w, frame.rgb());
            let cluster = self.describe(next, &moments, &plane);
            if self.clusters.len() < MAX_CLUSTERS {
                self.clusters.push(cluster);
            } else if let Some(smallest) = self.clusters.iter_mut().min_by_key(|c| c.pixels)
                && smallest.pixels < cluster.pixels
            {
                *smallest = cluster;
            }
            next += 1;
        }
        self.merge_fragments(w, frame.rgb(), &plane);
        // Pixels of dropped clusters are no object.
        self.kept.clear();
        self.kept.resize(next as usize + 1, false);
        for c in &self.clusters {
            self.kept[c.label as usize] = true;
        }
        for l in self.labels.iter_mut() {
            if *l != 0 && !self.kept.get(*l as usize).copied().unwrap_or(false) {
                *l = 0;
            }
        }
        self.clusters.sort_by_key(|c| std::cmp::Reverse(c.pixels));
        &self.clusters
    }

    /// Floods `label` from `seed` over the object pixels within the gap, into `self.members`.
    fn grow(&mut self, seed: usize, label: u32, w: usize, h: usize) {
        self.queue.clear();
        self.members.clear();
        self.queue.push(seed as u32);
        self.labels[seed] = label;
        while let Some(i) = self.queue.pop() {
            self.members.push(i);
            let i = i as usize;
            let neighbours = [
                (!i.is_multiple_of(w)).then(|| i - 1),
                (i % w + 1 < w).then(|| i + 1),
                (i >= w).then(|| i - w),
                (i / w + 1 < h).then(|| i + w),
            ];
            for j in neighbours.into_iter().flatten() {
                if self.labels[j] == 0
                    && !self.heights[j].is_nan()
                    && self.points[i].distance(self.points[j]) <= self.config.max_gap_m
                {
                    self.labels[j] = label;
                    self.queue.push(j as u32);
                }
            }
        }
    }
}
