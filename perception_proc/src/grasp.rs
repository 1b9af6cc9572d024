//! Top-down grasp poses from an object's oriented box: the fingers close across the narrower
//! horizontal side, and the finger and hand boxes of the Panda gripper, open as the controller
//! opens them (fully, 0.08 m), are checked with parry3d against the neighbouring objects and the
//! table over several yaws; the narrowest free one is kept.

use crate::objectness::{Cluster, axis_angle_rad};
use crate::plane::TablePlane;
use glam::{DVec3, Vec3};
use parry3d::math::{Pose, Rotation, Vector};
use parry3d::query;
use parry3d::shape::Cuboid;
use shm_types::Pose as WirePose;
use shm_types::motion::MAX_GRIPPER_WIDTH_M;

// The gripper's boxes, as config/panda.urdf models them for the controller's own check (plus a
// little: the finger pad's bottom 8 mm below the TCP where the URDF has 5 mm).
/// Finger pad size: along the closing direction, across it, and height, m.
const FINGER_M: [f32; 3] = [0.02, 0.022, 0.054];
/// Lowest point of a finger below the TCP, m.
const FINGER_BELOW_TCP_M: f32 = 0.008;
/// The hand body: along the closing direction, across it, height, m; its underside sits this
/// far above the TCP.
const HAND_M: [f32; 3] = [0.22, 0.06, 0.08];
const HAND_ABOVE_TCP_M: f32 = 0.0234;
use shm_types::motion::GRASP_DEPTH_M;
/// Least height of the object the finger pads must cover, m.
const MIN_PAD_OVERLAP_M: f64 = 0.005;

/// Why an object cannot be grasped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GraspVerdict {
    /// A collision-free grasp exists.
    Graspable,
    /// Wider than the gripper opens across every side.
    TooWide,
    /// Every yaw tried collides with a neighbour or the table.
    Blocked,
    /// So flat that the fingertips, kept clear of the table, would not reach its sides.
    TooFlat,
}

/// A grasp for one object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grasp {
    /// TCP pose in the base frame (z axis down, fingers closing along its y axis).
    pub tcp_in_base: WirePose,
    /// Object width across the fingers, m.
    pub width_m: f64,
    /// Whether it may be grasped.
    pub verdict: GraspVerdict,
}

/// The grasp planner's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspPlanner {
    /// Clearance from neighbours, m.
    pub clearance_m: f64,
    /// Clearance of the fingertips from the table, m: at least the controller's collision
    /// margin, or the controller would refuse the grasp.
    pub table_clearance_m: f64,
    /// The table top the controller checks against (`workspace.table_top_z_m`), base z, m:
    /// fingertips keep their clearance from it too, whatever plane perception fitted.
    pub table_floor_z_m: f64,
    /// Free opening an object must leave in the open gripper (both sides together), m: an
    /// object is graspable across a side only if that side + margin fits in 0.08 m.
    pub margin_m: f64,
}

/// An object's oriented box standing on the table: centre, half extents, yaw.
struct Obstacle {
    pose: Pose,
    shape: Cuboid,
}

fn obstacle(c: &Cluster, inflate: f32) -> Obstacle {
    let yaw = c.yaw_rad() as f32;
    let e = c.extent_m.map(|v| v as f32);
    Obstacle {
        pose: Pose::from_parts(
            Vec3::from(c.centroid_in_base_m.map(|v| v as f32)),
            Rotation::from_rotation_z(yaw),
        ),
        shape: Cuboid::new(Vector::new(
            e[0] / 2.0 + inflate,
            e[1] / 2.0 + inflate,
            e[2] / 2.0 + inflate,
        )),
    }
}

/// Distance from the TCP to a fully open finger's centre line, m.
fn half_open() -> f64 {
    MAX_GRIPPER_WIDTH_M / 2.0 + f64::from(FINGER_M[0]) / 2.0
}

/// Height of the plane below `p` (base z where the vertical through `p` meets it), m.
fn plane_z(plane: &TablePlane, p: DVec3) -> f64 {
    let n = plane.normal;
    if n.z.abs() < 1e-6 {
        return p.z;
    }
    -(n.x * p.x + n.y * p.y + plane.offset) / n.z
}

impl GraspPlanner {
    /// The grasp of `clusters[index]` among the others, above `plane`.
    pub fn plan(&self, clusters: &[Cluster], index: usize, plane: &TablePlane) -> Grasp {
        let c = &clusters[index];
        let major = DVec3::from(c.major_axis_in_base);
        let minor = DVec3::Z.cross(major).normalize_or(DVec3::Y);
        let [length, width, height] = c.extent_m;
        let top = c.top_in_base_m[2].max(c.centroid_in_base_m[2] + height / 2.0);
        let (x, y) = (c.centroid_in_base_m[0], c.centroid_in_base_m[1]);
        // Deep enough to hold, the hand clear of the top: at most half the height.
        let hold_z = (top - GRASP_DEPTH_M).max(top - height / 2.0);
        let fits = |span: f64| span + self.margin_m <= MAX_GRIPPER_WIDTH_M;
        // Both sides, each straight and turned by up to 30 degrees; the narrowest span first.
        let mut options: Vec<(DVec3, f64)> = Vec::with_capacity(10);
        for (dir, w, other) in [(minor, width, length), (major, length, width)] {
            for tilt in [0.0f64, 15.0, -15.0, 30.0, -30.0] {
                let (s, co) = tilt.to_radians().sin_cos();
                let d = DVec3::new(dir.x * co - dir.y * s, dir.x * s + dir.y * co, 0.0);
                // Turning the fingers off the box's axis widens what they must span.
                let span = w * co.abs() + other * s.abs();
                if fits(span) {
                    options.push((d, span));
                }
            }
        }
        options.sort_by(|a, b| a.1.total_cmp(&b.1));
        let pose_of = |dir: DVec3, tcp_z: f64| {
            // Fingers close along the TCP's y axis: y = (sin yaw, -cos yaw).
            let yaw = axis_angle_rad(dir.x.atan2(-dir.y));
            WirePose {
                translation_m: [x, y, tcp_z],
                rotation_xyzw: [(yaw / 2.0).cos(), (yaw / 2.0).sin(), 0.0, 0.0],
            }
        };
        let Some(&(first_dir, first_width)) = options.first() else {
            return Grasp {
                tcp_in_base: pose_of(minor, hold_z),
                width_m: width.min(MAX_GRIPPER_WIDTH_M),
                verdict: GraspVerdict::TooWide,
            };
        };
        let neighbours: Vec<Obstacle> = clusters
            .iter()
            .enumerate()
            .filter(|(k, _)| *k != index)
            .map(|(_, o)| obstacle(o, self.clearance_m as f32))
            .collect();
        let mut verdict = GraspVerdict::TooFlat;
        for &(dir, span) in &options {
            // High enough that both open fingertips keep the clearance, measured vertically.
            let tcp_z = hold_z.max(self.lowest_tcp_z(x, y, dir, plane));
            if top < tcp_z - f64::from(FINGER_BELOW_TCP_M) + MIN_PAD_OVERLAP_M {
                continue;
            }
            verdict = GraspVerdict::Blocked;
            if self.is_free(DVec3::new(x, y, tcp_z), dir, &neighbours) {
                return Grasp {
                    tcp_in_base: pose_of(dir, tcp_z),
                    width_m: span,
                    verdict: GraspVerdict::Graspable,
                };
            }
        }
        Grasp {
            tcp_in_base: pose_of(first_dir, hold_z),
            width_m: first_width,
            verdict,
        }
    }

    /// The lowest TCP height at (x, y) for which both fully open fingertips, closing along
    /// `dir`, are `table_clearance_m` above the table under them and above `table_floor_z_m`.
    fn lowest_tcp_z(&self, x: f64, y: f64, dir: DVec3, plane: &TablePlane) -> f64 {
        [1.0, -1.0]
            .into_iter()
            .map(|side| {
                let tip = DVec3::new(x, y, 0.0) + dir * (side * half_open());
                plane_z(plane, tip).max(self.table_floor_z_m)
            })
            .fold(f64::NEG_INFINITY, f64::max)
            + f64::from(FINGER_BELOW_TCP_M)
            + self.table_clearance_m
    }

    /// Whether the fully open gripper at `tcp` closing along `dir` clears every neighbour.
    fn is_free(&self, tcp: DVec3, dir: DVec3, neighbours: &[Obstacle]) -> bool {
        // The controller opens fully before the approach: check the fingers where they will be.
        let half_open = half_open();
        let yaw = dir.y.atan2(dir.x) as f32;
        let rot = Rotation::from_rotation_z(yaw);
        let at = |v: DVec3| Vec3::new(v.x as f32, v.y as f32, v.z as f32);
        let finger_z = f64::from(FINGER_M[2]) / 2.0 - f64::from(FINGER_BELOW_TCP_M);
        let finger = Cuboid::new(Vector::from(FINGER_M) / 2.0);
        let hand = Cuboid::new(Vector::from(HAND_M) / 2.0);
        let parts = [
            (
                Pose::from_parts(at(tcp + dir * half_open + DVec3::Z * finger_z), rot),
                finger,
            ),
            (
                Pose::from_parts(at(tcp - dir * half_open + DVec3::Z * finger_z), rot),
                finger,
            ),
            (
                Pose::from_parts(
                    at(tcp + DVec3::Z * f64::from(HAND_ABOVE_TCP_M + HAND_M[2] / 2.0)),
                    rot,
                ),
                hand,
            ),
        ];
        parts.iter().all(|(pose, shape)| {
            neighbours.iter().all(|o| {
                // An unsupported pair would be an error: count it as a collision.
                query::intersection_test(pose, shape, &o.pose, &o.shape)
                    .is_ok_and(|i| !i.intersecting)
            })
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cluster(x: f64, y: f64, extent: [f64; 3], yaw: f64) -> Cluster {
        Cluster {
            label: 1,
            pixels: 500,
            bbox_px: [0.0; 4],
            centre_px: [0.0; 2],
            image_axis_rad: 0.0,
            mean_depth_m: 1.0,
            centroid_in_base_m: [x, y, extent[2] / 2.0],
            extent_m: extent,
            major_axis_in_base: [yaw.cos(), yaw.sin(), 0.0],
            top_in_base_m: [x, y, extent[2]],
            mean_rgb: [128.0; 3],
        }
    }

    const TABLE: TablePlane = TablePlane {
        normal: DVec3::Z,
        offset: 0.0,
        support: 1.0,
    };
    const PLANNER: GraspPlanner = GraspPlanner {
        clearance_m: 0.01,
        table_clearance_m: 0.01,
        table_floor_z_m: 0.0,
        margin_m: 0.006,
    };

    /// Direction the fingers close along for a wire pose: the TCP's y axis.
    fn closing(p: &WirePose) -> [f64; 3] {
        p.rotate([0.0, 1.0, 0.0])
    }

    #[test]
    fn closes_across_the_narrow_side_and_marks_wide_objects() {
        // A banana along base x: the fingers close along y.
        let banana = [cluster(0.5, 0.0, [0.18, 0.04, 0.04], 0.0)];
        let g = PLANNER.plan(&banana, 0, &TABLE);
        assert_eq!(g.verdict, GraspVerdict::Graspable);
        assert!(
            closing(&g.tcp_in_base)[1].abs() > 0.99,
            "{:?}",
            closing(&g.tcp_in_base)
        );
        assert!((g.width_m - 0.04).abs() < 1e-9);
        // The TCP the grasp depth below the 4 cm top (more than half the height).
        assert!((g.tcp_in_base.translation_m[2] - (0.04 - GRASP_DEPTH_M)).abs() < 1e-9);
        let plate = [cluster(0.5, 0.0, [0.21, 0.2, 0.02], 0.3)];
        assert_eq!(
            PLANNER.plan(&plate, 0, &TABLE).verdict,
            GraspVerdict::TooWide
        );
    }

    #[test]
    fn checks_the_fingers_fully_open_and_refuses_flat_objects() {
        // A box 3 cm beside a banana: clear of fingers opened to the banana's width + 1 cm, but
        // in the way of fingers opened fully, as the controller opens them.
        let banana = cluster(0.5, 0.0, [0.18, 0.04, 0.04], 0.0);
        let neighbour = cluster(0.5, 0.07, [0.2, 0.02, 0.06], 0.0);
        assert_eq!(
            PLANNER.plan(&[banana, neighbour], 0, &TABLE).verdict,
            GraspVerdict::Blocked
        );
        // 1.2 cm tall: the fingertips, 1 cm above the table, would close over it.
        let flat = [cluster(0.5, 0.0, [0.1, 0.03, 0.012], 0.0)];
        assert_eq!(
            PLANNER.plan(&flat, 0, &TABLE).verdict,
            GraspVerdict::TooFlat
        );
        // A spoon 1.8 cm tall is taken with the TCP raised to keep the tips off the table.
        let spoon = [cluster(0.5, 0.0, [0.17, 0.04, 0.018], 0.0)];
        let g = PLANNER.plan(&spoon, 0, &TABLE);
        assert_eq!(g.verdict, GraspVerdict::Graspable);
        assert!((g.tcp_in_base.translation_m[2] - 0.018).abs() < 1e-9);
        // On a table fitted 2 degrees off level the TCP rises with the higher fingertip.
        let t = 2f64.to_radians();
        let tilted = TablePlane {
            normal: DVec3::new(0.0, -t.sin(), t.cos()),
            offset: 0.0,
            support: 1.0,
        };
        let g = PLANNER.plan(&spoon, 0, &tilted);
        assert_eq!(g.verdict, GraspVerdict::Graspable);
        assert!((g.tcp_in_base.translation_m[2] - (0.018 + 0.05 * t.tan())).abs() < 1e-4);
        // 7.4 cm fits with the 6 mm margin, 7.5 cm does not.
        let fits = [cluster(0.5, 0.0, [0.074, 0.074, 0.07], 0.0)];
        assert_eq!(
            PLANNER.plan(&fits, 0, &TABLE).verdict,
            GraspVerdict::Graspable
        );
        let wide = [cluster(0.5, 0.0, [0.075, 0.075, 0.07], 0.0)];
        assert_eq!(
            PLANNER.plan(&wide, 0, &TABLE).verdict,
            GraspVerdict::TooWide
        );
    }

    #[test]
    fn turns_away_from_a_neighbour_or_reports_blocked() {
        // A can with a box just beside it along y: closing along y would put a finger in it.
        let can = cluster(0.5, 0.0, [0.066, 0.066, 0.12], 0.0);
        let wall = cluster(0.5, 0.075, [0.3, 0.04, 0.2], 0.0);
        let g = PLANNER.plan(&[can, wall], 0, &TABLE);
        assert_eq!(g.verdict, GraspVerdict::Graspable);
        assert!(
            closing(&g.tcp_in_base)[1].abs() < 0.9,
            "{:?}",
            closing(&g.tcp_in_base)
        );
        // Walled in on all four sides: nothing fits.
        let others = [
            cluster(0.5, 0.075, [0.3, 0.04, 0.2], 0.0),
            cluster(0.5, -0.075, [0.3, 0.04, 0.2], 0.0),
            cluster(0.575, 0.0, [0.04, 0.3, 0.2], 0.0),
            cluster(0.425, 0.0, [0.04, 0.3, 0.2], 0.0),
        ];
        let mut all = vec![can];
        all.extend(others);
        assert_eq!(PLANNER.plan(&all, 0, &TABLE).verdict, GraspVerdict::Blocked);
    }
}
