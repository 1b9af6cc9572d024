//! The solids of a scene as parry3d shapes placed in the base frame.

use crate::catalog::Primitive;
use crate::scene::{Scene, SceneObject};
use parry3d::math::{Pose, Rotation, Vector};
use parry3d::shape::{Ball, Capsule, ConvexPolyhedron, Cuboid, Cylinder, SharedShape};

/// Thickness of the table slab below its top, m.
const TABLE_THICKNESS_M: f32 = 0.04;

/// One primitive of the scene, placed.
#[derive(Clone)]
pub struct Solid {
    /// The shape, in its own frame.
    pub shape: SharedShape,
    /// Pose of the shape's frame in the base frame.
    pub pose_in_base: Pose,
    /// Surface colour, 8-bit RGB.
    pub rgb: [u8; 3],
    /// Ground-truth object id ([`SceneObject::id`]); 0 for the table.
    pub object_id: u32,
}

/// Every solid of `scene`: the table slab, then each object's parts.
pub fn scene_solids(scene: &Scene) -> Vec<Solid> {
    scene_solids_at(scene, |_| None)
}

/// Every solid of `scene`, each object's parts placed at `frame_of(id)` (its frame in the base
/// frame: see [`SceneObject::frame`]) where that gives one, else where the scene puts it.
pub fn scene_solids_at(scene: &Scene, frame_of: impl Fn(u32) -> Option<Pose>) -> Vec<Solid> {
    let t = &scene.table;
    let half = Vector::new(
        (t.max_m[0] - t.min_m[0]) / 2.0,
        (t.max_m[1] - t.min_m[1]) / 2.0,
        TABLE_THICKNESS_M / 2.0,
    );
    let mut solids = vec![Solid {
        shape: SharedShape::new(Cuboid::new(half)),
        pose_in_base: Pose::from_translation(Vector::new(
            (t.max_m[0] + t.min_m[0]) / 2.0,
            (t.max_m[1] + t.min_m[1]) / 2.0,
            t.top_z_m - TABLE_THICKNESS_M / 2.0,
        )),
        rgb: t.rgb,
        object_id: 0,
    }];
    for object in &scene.objects {
        let frame = frame_of(object.id).unwrap_or_else(|| object.frame());
        solids.extend(object_solids_at(object, frame));
    }
    solids
}

/// The parts of `object`, placed in the base frame where the scene puts it.
pub fn object_solids(object: &SceneObject) -> Vec<Solid> {
    object_solids_at(object, object.frame())
}

/// The parts of `object` with its frame at `object_in_base`.
pub fn object_solids_at(object: &SceneObject, object_in_base: Pose) -> Vec<Solid> {
    let size = Vector::from(object.size_m);
    object
        .entry
        .solid_parts()
        .iter()
        .map(|part| {
            let part_size = Vector::from(part.size) * size;
            let centre = Vector::from(part.at) * size;
            let (shape, rotation) = primitive(part.shape, part_size);
            Solid {
                shape,
                pose_in_base: object_in_base * Pose::from_parts(centre, rotation),
                rgb: object.entry.rgb[part.color],
                object_id: object.id,
            }
        })
        .collect()
}

/// A primitive of full size `size` (m) centred on its frame, and the rotation that puts its
/// axis where the catalog says (cylinders along z, capsules along x).
fn primitive(kind: Primitive, size: Vector) -> (SharedShape, Rotation) {
    let h = size / 2.0;
    match kind {
        Primitive::Sphere | Primitive::Compound => (
            SharedShape::new(Ball::new(h.min_element())),
            Rotation::IDENTITY,
        ),
        Primitive::Box => (SharedShape::new(Cuboid::new(h)), Rotation::IDENTITY),
        Primitive::Capsule => {
            let r = h.y.min(h.z);
            (
                SharedShape::new(Capsule::new_x((h.x - r).max(0.0), r)),
                Rotation::IDENTITY,
            )
        }
        Primitive::Cylinder if (h.x - h.y).abs() <= 0.02 * h.x.max(h.y) => (
            // parry's cylinder stands along y: turn it onto z.
            SharedShape::new(Cylinder::new(h.z, h.x.min(h.y))),
            Rotation::from_rotation_x(std::f32::consts::FRAC_PI_2),
        ),
        Primitive::Cylinder => (
            hull(h, |a, _| Vector::new(a.cos(), a.sin(), 0.0), &[-1.0, 1.0]),
            Rotation::IDENTITY,
        ),
        Primitive::Ellipsoid => {
            let rings: Vec<f32> = (1..10).map(|i| (i as f32 / 10.0 * 2.0) - 1.0).collect();
            let rings: Vec<f32> = [-1.0].into_iter().chain(rings).chain([1.0]).collect();
            (
                hull(
                    h,
                    |a, z: f32| {
                        // A flat base half as wide as the waist: a pear or a potato rests on
                        // the table instead of balancing on a point and rolling away.
                        let r = if z <= -1.0 {
                            0.5
                        } else {
                            (1.0 - z * z).max(0.0).sqrt()
                        };
                        Vector::new(r * a.cos(), r * a.sin(), 0.0)
                    },
                    &rings,
                ),
                Rotation::IDENTITY,
            )
        }
    }
}

/// Convex hull of rings of 24 points at heights `rings` (in [-1, 1]), ring shape `ring(angle,
/// z)` in the unit square, scaled by the half-extents `h`.
fn hull(h: Vector, ring: impl Fn(f32, f32) -> Vector, rings: &[f32]) -> SharedShape {
    let mut points = Vec::with_capacity(24 * rings.len());
    for &z in rings {
        for k in 0..24 {
            let a = k as f32 / 24.0 * std::f32::consts::TAU;
            let p = ring(a, z);
            points.push(Vector::new(p.x * h.x, p.y * h.y, z * h.z));
        }
    }
    match ConvexPolyhedron::from_convex_hull(&points) {
        Some(c) => SharedShape::new(c),
        // Degenerate only for a zero-sized axis, which the catalog refuses; keep a box.
        None => SharedShape::new(Cuboid::new(h)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Scene;
    use parry3d::query::Ray;

    #[test]
    fn every_solid_has_the_objects_height_and_stands_on_the_table() {
        let scene = Scene::default_scene().unwrap();
        for object in &scene.objects {
            let solids = object_solids(object);
            let (lo, hi) = solids.iter().fold((f32::MAX, f32::MIN), |(lo, hi), s| {
                let aabb = s.shape.compute_aabb(&s.pose_in_base);
                (lo.min(aabb.mins.z), hi.max(aabb.maxs.z))
            });
            assert!(lo.abs() < 2e-3, "{} bottom {lo}", object.entry.name);
            assert!(
                (hi - object.size_m[2]).abs() < 2e-3,
                "{} top {hi}",
                object.entry.name
            );
            // A ray straight down through the centre hits the object's top.
            let c = object.centre();
            let ray = Ray::new(Vector::new(c.x, c.y, 1.0), Vector::new(0.0, 0.0, -1.0));
            let hit = solids
                .iter()
                .filter_map(|s| s.shape.cast_ray(&s.pose_in_base, &ray, 2.0, true))
                .fold(f32::MAX, f32::min);
            assert!(hit < 1.0, "{}", object.entry.name);
        }
    }
}
