//! Top-down grasps of scene objects from their ground truth, for the hardware-in-the-loop runs
//! that have no perception: the same geometry the perception stage plans with (fingers closing
//! across the narrow side, the hand's underside kept above the object's top), for objects
//! whose sides are vertical where the fingers close (boxes and cylinders, the part at the TCP
//! spanning the whole footprint), so the width the fingers stop at is the object's width.

use crate::catalog::Primitive;
use crate::scene::SceneObject;
use shm_types::motion::{GRASP_DEPTH_M, MAX_GRIPPER_WIDTH_M};
use shm_types::{GroundingResult, ObjectGrounding, Pose, SceneTruth};

/// Lowest TCP height above the table, m: the fingertips reach 5 mm below the TCP, and the
/// controller keeps them its collision margin (1 cm by default) above the table.
pub const MIN_TCP_ABOVE_TABLE_M: f64 = 0.018;

/// Where to put the TCP and how wide the object is between the fingers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthGrasp {
    /// Ground-truth id of the object.
    pub id: u32,
    /// TCP pose, base frame (z axis down, fingers closing along its y axis).
    pub tcp_in_base: Pose,
    /// Width between the fingers, m.
    pub width_m: f64,
}

/// The grasp of `object` (standing on a table at `table_z_m`, base frame, m), if it has
/// vertical sides and fits between the open fingers with `margin_m` to spare.
pub fn truth_grasp(object: &SceneObject, table_z_m: f64, margin_m: f64) -> Option<TruthGrasp> {
    let parts = object.entry.solid_parts();
    let [sx, sy, h] = object.size_m.map(f64::from);
    let width = sx.min(sy);
    if width + margin_m > MAX_GRIPPER_WIDTH_M {
        return None;
    }
    // The fingers close along the object's shorter axis.
    let yaw_object = f64::from(object.yaw_rad);
    let across = if sx <= sy {
        yaw_object
    } else {
        yaw_object + core::f64::consts::FRAC_PI_2
    };
    let (dx, dy) = (across.cos(), across.sin());
    // The TCP's y axis is (sin yaw, -cos yaw) for the wire pose below.
    let yaw = dx.atan2(-dy);
    let base = f64::from(object.base_z_m);
    let top = base + h;
    let z = (top - GRASP_DEPTH_M)
        .max(base + h / 2.0)
        .max(table_z_m + MIN_TCP_ABOVE_TABLE_M);
    // The part the fingers close on: straight sides over the whole footprint.
    let at = (z - base) / h;
    let held = parts
        .iter()
        .find(|p| (p.at[2] - p.size[2] / 2.0..=p.at[2] + p.size[2] / 2.0).contains(&(at as f32)))?;
    let straight = matches!(held.shape, Primitive::Box | Primitive::Cylinder);
    if !straight
        || held.size[0] < 0.99
        || held.size[1] < 0.99
        || parts.iter().any(|p| p.shape == Primitive::Compound)
    {
        return None;
    }
    Some(TruthGrasp {
        id: object.id,
        tcp_in_base: Pose {
            translation_m: [
                f64::from(object.position_m[0]),
                f64::from(object.position_m[1]),
                z,
            ],
            rotation_xyzw: [(yaw / 2.0).cos(), (yaw / 2.0).sin(), 0.0, 0.0],
        },
        width_m: width,
    })
}

/// The world's objects (`truth`: where they are now, see [`crate::Scene::truth_at`]) as perception
/// would report them to the controller (centroid, oriented extent, id), so the controller's
/// collision check keeps motions clear of them when no perception runs; nothing else in it is
/// meaningful. An object is taken as standing upright on its frame. `camera_in_base` is the
/// configured camera pose the grounding says it was placed with (the controller refuses one
/// placed with another).
pub fn truth_grounding(truth: &SceneTruth, camera_in_base: Pose) -> GroundingResult {
    let mut g = GroundingResult {
        camera_in_base,
        ..Default::default()
    };
    for (slot, o) in g.objects.iter_mut().zip(truth.objects()) {
        let [sx, sy, h] = o.size_m;
        let (major, minor, yaw) = if sx >= sy {
            (sx, sy, o.yaw_rad)
        } else {
            (sy, sx, o.yaw_rad + core::f64::consts::FRAC_PI_2)
        };
        // A box's axis has no sign.
        let yaw = shm_types::axis_angle_rad(yaw);
        let p = o.position_in_base_m;
        *slot = ObjectGrounding {
            id: u64::from(o.id),
            centroid_in_base_m: [p[0], p[1], p[2] + h / 2.0],
            extent_m: [major, minor, h],
            yaw_rad: yaw,
            ..Default::default()
        };
        g.n_objects += 1;
    }
    g
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Catalog, Scene, SceneLayout};

    #[test]
    fn fingers_close_across_the_narrow_side_below_the_top() {
        let catalog = Catalog::builtin().unwrap();
        let mut found = 0;
        for seed in 0..20 {
            let scene = Scene::generate(&catalog, &SceneLayout::default(), seed);
            for o in &scene.objects {
                let Some(g) = truth_grasp(o, 0.0, 0.006) else {
                    continue;
                };
                found += 1;
                let closing = g.tcp_in_base.rotate([0.0, 1.0, 0.0]);
                let (s, c) = o.yaw_rad.sin_cos();
                let narrow = if o.size_m[0] <= o.size_m[1] {
                    [c, s]
                } else {
                    [-s, c]
                };
                let along = f64::from(narrow[0]) * closing[0] + f64::from(narrow[1]) * closing[1];
                assert!(along.abs() > 0.999, "{closing:?} vs {narrow:?}");
                assert!(g.tcp_in_base.rotate([0.0, 0.0, 1.0])[2] < -0.999);
                let top = f64::from(o.base_z_m + o.size_m[2]);
                let z = g.tcp_in_base.translation_m[2];
                // The hand's underside (0.0234 m above the TCP) stays above the top.
                assert!(z + 0.0234 > top && z < top && z >= MIN_TCP_ABOVE_TABLE_M);
            }
        }
        assert!(found > 10, "{found}");
    }
}
