//! What one cluster is: its image moments, and its oriented box on the table plane, completed
//! by symmetry where the camera cannot see (the back of a rounded object).

use super::{Cluster, Objectness};
use crate::plane::TablePlane;
use glam::DVec2;

/// Sums over one cluster's pixels.
#[derive(Debug, Clone, Copy)]
pub(super) struct Moments {
    pub(super) n: f64,
    uv: DVec2,
    uu: f64,
    uv_cross: f64,
    vv: f64,
    uv_min: DVec2,
    uv_max: DVec2,
    /// Sum of the pixels' colours, 8-bit units.
    rgb: [f64; 3],
}

impl Moments {
    const EMPTY: Self = Self {
        n: 0.0,
        uv: DVec2::ZERO,
        uu: 0.0,
        uv_cross: 0.0,
        vv: 0.0,
        uv_min: DVec2::splat(f64::INFINITY),
        uv_max: DVec2::splat(f64::NEG_INFINITY),
        rgb: [0.0; 3],
    };
}

impl Objectness {
    /// Moments of the pixels in `self.members` (`w`: image width; `rgb`: the frame's colours).
    pub(super) fn moments(&self, w: usize, rgb: &[u8]) -> Moments {
        let mut m = Moments::EMPTY;
        for &i in &self.members {
            let i = i as usize;
            let (u, v) = ((i % w) as f64 + 0.5, (i / w) as f64 + 0.5);
            m.n += 1.0;
            m.uv += DVec2::new(u, v);
            m.uu += u * u;
            m.uv_cross += u * v;
            m.vv += v * v;
            m.uv_min = m.uv_min.min(DVec2::new(u - 0.5, v - 0.5));
            m.uv_max = m.uv_max.max(DVec2::new(u + 0.5, v + 0.5));
            for (k, s) in m.rgb.iter_mut().enumerate() {
                *s += f64::from(rgb[3 * i + k]);
            }
        }
        m
    }

    /// The cluster of the pixels in `self.members`.
    pub(super) fn describe(&mut self, label: u32, m: &Moments, plane: &TablePlane) -> Cluster {
        let centre = m.uv / m.n;
        let cov = [
            m.uu / m.n - centre.x * centre.x,
            m.uv_cross / m.n - centre.x * centre.y,
            m.vv / m.n - centre.y * centre.y,
        ];
        let image_axis_rad = 0.5 * (2.0 * cov[1]).atan2(cov[0] - cov[2]);
        // Footprint in the plane: a basis (e1, e2) of the plane, points projected onto it.
        let nrm = plane.normal;
        let e1 = nrm.any_orthonormal_vector();
        let e2 = nrm.cross(e1);
        let (mut s, mut ss) = (DVec2::ZERO, [0.0; 3]);
        for &i in &self.members {
            let p = self.points[i as usize];
            let q = DVec2::new(e1.dot(p), e2.dot(p));
            s += q;
            ss[0] += q.x * q.x;
            ss[1] += q.x * q.y;
            ss[2] += q.y * q.y;
        }
        let k = self.members.len() as f64;
        let mean = s / k;
        let c = [
            ss[0] / k - mean.x * mean.x,
            ss[1] / k - mean.x * mean.y,
            ss[2] / k - mean.y * mean.y,
        ];
        let angle = 0.5 * (2.0 * c[1]).atan2(c[0] - c[2]);
        let major = DVec2::new(angle.cos(), angle.sin());
        let minor = DVec2::new(-major.y, major.x);
        let mut depth = 0.0;
        let (along, across, heights) =
            (&mut self.along, &mut self.across, &mut self.member_heights);
        along.clear();
        across.clear();
        heights.clear();
        for &i in &self.members {
            let p = self.points[i as usize];
            let q = DVec2::new(e1.dot(p), e2.dot(p)) - mean;
            along.push(q.dot(major));
            across.push(q.dot(minor));
            heights.push(self.heights[i as usize]);
            depth += (p - self.eye).dot(self.optical_axis);
        }
        // Quantiles, not extremes: depth noise scatters a few points far along their rays.
        let top = spread(heights).1;
        // The camera sees the front and the top; the back of a rounded object is hidden. Its
        // top is not: along an axis that points away from the camera, the far end is completed
        // by symmetry about the centre of the top band (by at most half the seen extent).
        let (mut top_sum, mut top_n) = (DVec2::ZERO, 0.0);
        for (k, &i) in self.members.iter().enumerate() {
            if self.heights[i as usize] >= top - TOP_BAND_M {
                top_sum += DVec2::new(along[k], across[k]);
                top_n += 1.0;
            }
        }
        let top_centre = if top_n > 0.0 {
            top_sum / top_n
        } else {
            DVec2::ZERO
        };
        let (lo_x, hi_x) = spread(along);
        let (lo_y, hi_y) = spread(across);
        let (mut lo, mut hi) = (DVec2::new(lo_x, lo_y), DVec2::new(hi_x, hi_y));
        let eye = DVec2::new(e1.dot(self.eye), e2.dot(self.eye));
        let away = (mean - eye).normalize_or_zero();
        for (axis, k) in [(major, 0), (minor, 1)] {
            let w = axis.dot(away);
            let cap = HIDDEN_GROWTH * (hi[k] - lo[k]);
            if w > HIDDEN_AXIS {
                hi[k] = hi[k].max((2.0 * top_centre[k] - lo[k]).min(hi[k] + cap));
            } else if w < -HIDDEN_AXIS {
                lo[k] = lo[k].min((2.0 * top_centre[k] - hi[k]).max(lo[k] - cap));
            }
        }
        // The major axis is the longer side after completion.
        let (major, minor, lo, hi) = if hi.x - lo.x >= hi.y - lo.y {
            (major, minor, lo, hi)
        } else {
            // Along the old minor axis, across the reversed old major one.
            (
                minor,
                -major,
                DVec2::new(lo.y, -hi.x),
                DVec2::new(hi.y, -lo.x),
            )
        };
        let mid = mean + major * (lo.x + hi.x) / 2.0 + minor * (lo.y + hi.y) / 2.0;
        // The point of the plane below the footprint centre, then up half the height.
        let on_plane = e1 * mid.x + e2 * mid.y - nrm * plane.offset;
        let centroid = on_plane + nrm * (top / 2.0);
        let major_in_base = (e1 * major.x + e2 * major.y).normalize();
        let top_point = centroid + nrm * (top / 2.0);
        Cluster {
            label,
            pixels: self.members.len(),
            bbox_px: [m.uv_min.x, m.uv_min.y, m.uv_max.x, m.uv_max.y],
            centre_px: centre.to_array(),
            image_axis_rad,
            mean_depth_m: depth / k,
            centroid_in_base_m: centroid.to_array(),
            extent_m: [hi.x - lo.x, hi.y - lo.y, top],
            major_axis_in_base: major_in_base.to_array(),
            top_in_base_m: top_point.to_array(),
            mean_rgb: m.rgb.map(|s| s / m.n),
        }
    }
}

/// How much an axis must point away from the camera for its far end to count as hidden
/// (cosine of the angle between them in the table plane).
const HIDDEN_AXIS: f64 = 0.3;
/// Largest completion of a hidden end, as a share of the extent seen.
const HIDDEN_GROWTH: f64 = 0.5;

/// Depth below an object's top that still counts as its top, m.
const TOP_BAND_M: f64 = 0.005;

/// Share of an object's points ignored at each end of its extents.
const TAIL: f64 = 0.003;

/// The [`TAIL`] and 1 - [`TAIL`] quantiles of `values` (reordered).
fn spread(values: &mut [f64]) -> (f64, f64) {
    let n = values.len();
    if n == 0 {
        return (0.0, 0.0);
    }
    let k = ((n as f64 * TAIL) as usize).min(n - 1);
    let lo = *values.select_nth_unstable_by(k, f64::total_cmp).1;
    let hi = *values.select_nth_unstable_by(n - 1 - k, f64::total_cmp).1;
    (lo, hi)
}
