//! The table plane from depth: RANSAC over base-frame points, refined by least squares on its
//! inliers. Nothing assumes the table is at z = 0 or level.

use glam::DVec3;

/// A plane `normal . p + offset = 0` in the base frame, `normal` a unit vector pointing to the
/// side the camera is on (up, for a table seen from above).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TablePlane {
    /// Unit normal, base frame.
    pub normal: DVec3,
    /// Offset, m.
    pub offset: f64,
    /// Share of the sampled points within the inlier band.
    pub support: f64,
}

impl TablePlane {
    /// Signed height of `p` (base frame, m) above the plane, m.
    pub fn height(&self, p: DVec3) -> f64 {
        self.normal.dot(p) + self.offset
    }
}

/// RANSAC parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneFit {
    /// Inlier band half-width, m.
    pub inlier_m: f64,
    /// Hypotheses tried.
    pub iterations: u32,
    /// Fewest share of the points that must support the plane.
    pub min_support: f64,
    /// Largest angle between the plane's normal and the base z axis, rad: a table may be off
    /// level, a wall or a box's side is not a table.
    pub max_tilt_rad: f64,
}

/// Points each RANSAC hypothesis is scored on.
const SCORING_POINTS: usize = 2000;

/// A small deterministic generator: the same frame always gives the same plane.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

impl PlaneFit {
    /// The dominant plane through `points` (base frame, m), its normal towards `camera_m`;
    /// `None` when fewer than `min_support` of the points lie on any plane tried.
    pub fn fit(&self, points: &[DVec3], camera_m: DVec3) -> Option<TablePlane> {
        if points.len() < 3 {
            return None;
        }
        let mut rng = SplitMix(points.len() as u64);
        // Hypotheses are scored on an even subset; the winner is counted and refined on all.
        let stride = (points.len() / SCORING_POINTS).max(1);
        let mut best: Option<(usize, DVec3, f64)> = None;
        for _ in 0..self.iterations {
            let (a, b, c) = (
                points[rng.below(points.len())],
                points[rng.below(points.len())],
                points[rng.below(points.len())],
            );
            let n = (b - a).cross(c - a);
            if n.length_squared() < 1e-10 {
                continue;
            }
            let n = n.normalize();
            if n.z.abs() < self.max_tilt_rad.cos() {
                continue;
            }
            let d = -n.dot(a);
            let count = points
                .iter()
                .step_by(stride)
                .filter(|p| (n.dot(**p) + d).abs() <= self.inlier_m)
                .count();
            if best.is_none_or(|(k, _, _)| count > k) {
                best = Some((count, n, d));
            }
        }
        let (_, n, d) = best?;
        let count = points
            .iter()
            .filter(|p| (n.dot(**p) + d).abs() <= self.inlier_m)
            .count();
        let support = count as f64 / points.len() as f64;
        if support < self.min_support {
            return None;
        }
        let (normal, offset) = refine(points, n, d, self.inlier_m);
        if normal.z.abs() < self.max_tilt_rad.cos() {
            return None;
        }
        let (normal, offset) = if normal.dot(camera_m) + offset < 0.0 {
            (-normal, -offset)
        } else {
            (normal, offset)
        };
        Some(TablePlane {
            normal,
            offset,
            support,
        })
    }
}

/// Least-squares plane through the inliers of (n, d): the covariance's least eigenvector, by
/// power iteration on `trace - C` (whose largest eigenvector it is), started from `n`.
fn refine(points: &[DVec3], n: DVec3, d: f64, band: f64) -> (DVec3, f64) {
    let inliers = || {
        points
            .iter()
            .filter(move |p| (n.dot(**p) + d).abs() <= band)
    };
    let count = inliers().count() as f64;
    let mean = inliers().fold(DVec3::ZERO, |s, p| s + *p) / count;
    let mut c = [[0.0; 3]; 3];
    for p in inliers() {
        let q = *p - mean;
        for i in 0..3 {
            for j in 0..3 {
                c[i][j] += q[i] * q[j] / count;
            }
        }
    }
    let trace = c[0][0] + c[1][1] + c[2][2];
    let mut v = n;
    for _ in 0..50 {
        let w = DVec3::new(
            trace * v.x - (c[0][0] * v.x + c[0][1] * v.y + c[0][2] * v.z),
            trace * v.y - (c[1][0] * v.x + c[1][1] * v.y + c[1][2] * v.z),
            trace * v.z - (c[2][0] * v.x + c[2][1] * v.y + c[2][2] * v.z),
        );
        if w.length_squared() < 1e-30 {
            break;
        }
        v = w.normalize();
    }
    (v, -v.dot(mean))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_a_tilted_raised_table_among_clutter() {
        // A table 0.1 m up, tilted 5 degrees about x, with boxes on it and a floor patch.
        let tilt = 5f64.to_radians();
        let normal = DVec3::new(0.0, -tilt.sin(), tilt.cos());
        let mut points = Vec::new();
        for i in 0..60 {
            for j in 0..60 {
                let (x, y) = (0.3 + i as f64 * 0.01, -0.3 + j as f64 * 0.01);
                let z = 0.1 + y * tilt.tan();
                let jitter = ((i * 7 + j * 13) % 5) as f64 * 0.0005;
                points.push(DVec3::new(x, y, z + jitter));
                if (i + j) % 3 == 0 {
                    points.push(DVec3::new(x, y, z + 0.05 + jitter));
                }
            }
        }
        for i in 0..500 {
            points.push(DVec3::new(i as f64 * 0.003, 0.5, -0.7));
        }
        let fit = PlaneFit {
            inlier_m: 0.005,
            iterations: 200,
            min_support: 0.2,
            max_tilt_rad: 25f64.to_radians(),
        };
        let plane = fit.fit(&points, DVec3::new(1.1, 0.0, 0.75)).unwrap();
        // A wall (normal along x) bigger than the table is not taken for it.
        let mut walled = points.clone();
        for i in 0..6000 {
            walled.push(DVec3::new(
                0.2,
                -0.5 + (i % 100) as f64 * 0.01,
                (i / 100) as f64 * 0.01,
            ));
        }
        let on_table = fit.fit(&walled, DVec3::new(1.1, 0.0, 0.75)).unwrap();
        assert!(on_table.normal.angle_between(normal) < 0.01, "{on_table:?}");
        assert!(plane.normal.angle_between(normal) < 0.01, "{plane:?}");
        let on_table = DVec3::new(0.5, 0.1, 0.1 + 0.1 * tilt.tan() + 0.001);
        assert!(plane.height(on_table).abs() < 0.003, "{plane:?}");
        assert!((plane.height(on_table + 0.05 * normal) - 0.05).abs() < 0.003);
        assert!(fit.fit(&points[..2], DVec3::ZERO).is_none());
    }
}
