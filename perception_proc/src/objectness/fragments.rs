//! Fragments back into their object. Depth alone cuts an object where one of its parts hides
//! behind another with a jump in depth (a mug's handle behind its body, a toy duck's head above
//! its back): the part comes out as a small cluster of the same colour whose footprint touches
//! the big one's and whose pixels border the big one's in the image. Such a cluster is merged
//! into its neighbour.

use super::{Cluster, Objectness};
use crate::plane::TablePlane;
use glam::Vec3;
use parry3d::math::{Pose, Rotation, Vector};
use parry3d::query;
use parry3d::shape::Cuboid;

/// A fragment has at most this share of its neighbour's pixels.
const MAX_SHARE: f64 = 0.35;
/// Largest gap between the footprints of a fragment and its object, m.
const MAX_GAP_M: f32 = 0.01;
/// Largest distance between their mean colours, 8-bit RGB units.
const MAX_COLOR_DISTANCE: f64 = 60.0;

/// The footprint of `c` as a box standing from the table to well above it, so that the distance
/// between two such boxes is the horizontal gap between the footprints.
fn footprint(c: &Cluster) -> (Pose, Cuboid) {
    let yaw = c.yaw_rad() as f32;
    let centre = c.centroid_in_base_m.map(|v| v as f32);
    (
        Pose::from_parts(
            Vec3::new(centre[0], centre[1], 0.0),
            Rotation::from_rotation_z(yaw),
        ),
        Cuboid::new(Vector::new(
            c.extent_m[0] as f32 / 2.0,
            c.extent_m[1] as f32 / 2.0,
            10.0,
        )),
    )
}

impl Objectness {
    /// Whether a pixel of `fragment` has a 4-neighbour labelled `other` in the image: the two
    /// were cut apart by a depth step, not lying side by side with a gap between them.
    fn touches(&self, fragment: &Cluster, other: u32, w: usize) -> bool {
        let h = self.labels.len() / w.max(1);
        let [u0, v0, u1, v1] = fragment.bbox_px.map(|x| x as usize);
        (v0..v1.min(h)).any(|v| {
            (u0..u1.min(w)).any(|u| {
                let i = v * w + u;
                self.labels[i] == fragment.label
                    && [
                        (u > 0).then(|| i - 1),
                        (u + 1 < w).then(|| i + 1),
                        (v > 0).then(|| i - w),
                        (v + 1 < h).then(|| i + w),
                    ]
                    .into_iter()
                    .flatten()
                    .any(|j| self.labels[j] == other)
            })
        })
    }

    /// Merges every fragment into the largest neighbour it belongs to, relabelling its pixels
    /// and describing the merged object anew.
    pub(super) fn merge_fragments(&mut self, w: usize, rgb: &[u8], plane: &TablePlane) {
        let n = self.clusters.len();
        let mut into: Vec<Option<usize>> = vec![None; n];
        let boxes: Vec<(Pose, Cuboid)> = self.clusters.iter().map(footprint).collect();
        for a in 0..n {
            let ca = &self.clusters[a];
            into[a] = (0..n)
                .filter(|&b| b != a)
                .filter(|&b| {
                    let cb = &self.clusters[b];
                    let colour = (0..3)
                        .map(|k| (ca.mean_rgb[k] - cb.mean_rgb[k]).powi(2))
                        .sum::<f64>()
                        .sqrt();
                    (ca.pixels as f64) < MAX_SHARE * cb.pixels as f64
                        && colour <= MAX_COLOR_DISTANCE
                        && query::distance(&boxes[a].0, &boxes[a].1, &boxes[b].0, &boxes[b].1)
                            .is_ok_and(|d| d.distance <= MAX_GAP_M)
                        && self.touches(ca, cb.label, w)
                })
                .max_by_key(|&b| self.clusters[b].pixels);
        }
        if into.iter().all(Option::is_none) {
            return;
        }
        // Follow chains (a into b into c) to the root; a root absorbs and is described anew.
        let root = |mut k: usize| {
            for _ in 0..n {
                match into[k] {
                    Some(next) => k = next,
                    None => break,
                }
            }
            k
        };
        let roots: Vec<usize> = (0..n).map(root).collect();
        for (k, &r) in roots.iter().enumerate() {
            if r == k {
                continue;
            }
            let (from, to) = (self.clusters[k].label, self.clusters[r].label);
            let [u0, v0, u1, v1] = self.clusters[k].bbox_px.map(|x| x as usize);
            for v in v0..v1 {
                for l in &mut self.labels[v * w + u0..v * w + u1] {
                    if *l == from {
                        *l = to;
                    }
                }
            }
        }
        let mut merged = Vec::with_capacity(n);
        for (k, &r) in roots.iter().enumerate() {
            if r != k {
                continue;
            }
            if !roots.iter().enumerate().any(|(j, &rj)| rj == k && j != k) {
                merged.push(self.clusters[k]);
                continue;
            }
            // The union's box bounds every absorbed fragment.
            let mut bbox = self.clusters[k].bbox_px;
            for (j, _) in roots
                .iter()
                .enumerate()
                .filter(|(j, rj)| **rj == k && *j != k)
            {
                let b = self.clusters[j].bbox_px;
                bbox = [
                    bbox[0].min(b[0]),
                    bbox[1].min(b[1]),
                    bbox[2].max(b[2]),
                    bbox[3].max(b[3]),
                ];
            }
            let label = self.clusters[k].label;
            self.members.clear();
            let [u0, v0, u1, v1] = bbox.map(|x| x as usize);
            for v in v0..v1 {
                for u in u0..u1 {
                    if self.labels[v * w + u] == label {
                        self.members.push((v * w + u) as u32);
                    }
                }
            }
            let moments = self.moments(w, rgb);
            merged.push(self.describe(label, &moments, plane));
        }
        self.clusters = merged;
    }
}
