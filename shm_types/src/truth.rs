//! The simulated world's ground truth, on a service of its own: the simulated user reads its
//! target from it and tests score perception against it. Nothing on the robot side subscribes.

use crate::grounding::MAX_OBJECTS;
use crate::text::Text;
use crate::validate::{Rejection, Validate, count, finite, index, within};
use crate::vocabulary::N_COLORS;
use iceoryx2::prelude::ZeroCopySend;

/// Marks the second colour of a single-coloured object.
pub const NO_COLOR: u8 = u8::MAX;

/// One object as it really is.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct TrueObject {
    /// Centre of its footprint on the table, and the table's height (x, y, z), base frame, m.
    pub position_in_base_m: [f64; 3],
    /// Rotation about the base z axis, rad.
    pub yaw_rad: f64,
    /// Size along its own axes (x, y, z), m.
    pub size_m: [f64; 3],
    /// Ground-truth id (1-based; the renderer's label image uses it).
    pub id: u32,
    /// Dominant and second colour, indices into [`crate::COLORS`] ([`NO_COLOR`]: none).
    pub colors: [u8; 2],
    /// Zero.
    pub reserved: [u8; 2],
    /// Category ("apple").
    pub category: Text,
}

impl Default for TrueObject {
    fn default() -> Self {
        Self {
            position_in_base_m: [0.0; 3],
            yaw_rad: 0.0,
            size_m: [0.0; 3],
            id: 0,
            colors: [0, NO_COLOR],
            reserved: [0; 2],
            category: Text::default(),
        }
    }
}

/// The scene: its objects, the user's target and what the user says.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("igrasp.SceneTruth.v1")]
#[repr(C)]
pub struct SceneTruth {
    /// Index into `objects` of the user's target.
    pub target: u32,
    /// Valid entries of `objects`.
    pub n_objects: u32,
    /// The objects.
    pub objects: [TrueObject; MAX_OBJECTS],
    /// The user's request.
    pub query: Text,
}

impl Default for SceneTruth {
    fn default() -> Self {
        Self {
            target: 0,
            n_objects: 0,
            objects: [TrueObject::default(); MAX_OBJECTS],
            query: Text::default(),
        }
    }
}

impl SceneTruth {
    /// The valid objects (clamped to capacity).
    pub fn objects(&self) -> &[TrueObject] {
        &self.objects[..(self.n_objects as usize).min(MAX_OBJECTS)]
    }

    /// The target, if the index is valid.
    pub fn target_object(&self) -> Option<&TrueObject> {
        self.objects().get(self.target as usize)
    }
}

impl Validate for SceneTruth {
    fn validate(&self) -> Result<(), Rejection> {
        count("truth.n_objects", u64::from(self.n_objects), MAX_OBJECTS)?;
        index(
            "truth.target",
            u64::from(self.target),
            self.objects().len().max(1),
        )?;
        self.query.checked("truth.query")?;
        for (i, o) in self.objects().iter().enumerate() {
            let check = || -> Result<(), Rejection> {
                finite("truth.objects.position_in_base_m", &o.position_in_base_m)?;
                finite("truth.objects.yaw_rad", &[o.yaw_rad])?;
                within("truth.objects.size_m", &o.size_m, 0.0, 2.0)?;
                index("truth.objects.colors", u64::from(o.colors[0]), N_COLORS)?;
                if o.colors[1] != NO_COLOR {
                    index("truth.objects.colors", u64::from(o.colors[1]), N_COLORS)?;
                }
                o.category.checked("truth.objects.category").map(|_| ())
            };
            check().map_err(|why| why.at_index(i))?;
        }
        Ok(())
    }
}

/// One object where the simulated world has it now.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct PlacedObject {
    /// Ground-truth id ([`TrueObject::id`]).
    pub id: u32,
    /// Zero.
    pub reserved: u32,
    /// Position of the object's frame (its footprint centre at the table top while it stands
    /// where the scene put it), base frame, m.
    pub position_in_base_m: [f64; 3],
    /// Orientation of the object's frame in the base frame, unit quaternion (x, y, z, w).
    pub orientation_xyzw: [f64; 4],
}

/// The poses of the simulated world's objects, published by the fake arm that moves them:
/// the camera renders them where they are and the ground truth follows.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("igrasp.ObjectPoses.v1")]
#[repr(C)]
pub struct ObjectPoses {
    /// The arm's cycle ([`crate::ArmState::seq`]) the poses belong to.
    pub arm_seq: u64,
    /// Valid entries of `objects`.
    pub n_objects: u32,
    /// Zero.
    pub reserved: u32,
    /// The objects.
    pub objects: [PlacedObject; MAX_OBJECTS],
}

impl ObjectPoses {
    /// The valid objects (clamped to capacity).
    pub fn objects(&self) -> &[PlacedObject] {
        &self.objects[..(self.n_objects as usize).min(MAX_OBJECTS)]
    }
}

/// How far a quaternion's norm may be from 1.
const QUATERNION_NORM_TOLERANCE: f64 = 1e-3;

impl Validate for ObjectPoses {
    fn validate(&self) -> Result<(), Rejection> {
        count("poses.n_objects", u64::from(self.n_objects), MAX_OBJECTS)?;
        for (i, o) in self.objects().iter().enumerate() {
            let check = || -> Result<(), Rejection> {
                within(
                    "poses.objects.position_in_base_m",
                    &o.position_in_base_m,
                    -10.0,
                    10.0,
                )?;
                finite("poses.objects.orientation_xyzw", &o.orientation_xyzw)?;
                let norm = o.orientation_xyzw.iter().map(|c| c * c).sum::<f64>().sqrt();
                within(
                    "poses.objects.orientation_xyzw.norm",
                    &[norm],
                    1.0 - QUATERNION_NORM_TOLERANCE,
                    1.0 + QUATERNION_NORM_TOLERANCE,
                )
            };
            check().map_err(|why| why.at_index(i))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_poses_are_named() {
        let mut p = ObjectPoses {
            n_objects: 1,
            ..Default::default()
        };
        p.objects[0].orientation_xyzw = [0.0, 0.0, 0.0, 1.0];
        assert!(p.validate().is_ok());
        p.objects[0].orientation_xyzw = [0.0, 0.0, 0.0, 2.0];
        assert!(p.validate().is_err());
        p.objects[0].orientation_xyzw = [0.0, 0.0, f64::NAN, 1.0];
        assert!(p.validate().is_err());
        p.n_objects = MAX_OBJECTS as u32 + 1;
        assert!(p.validate().is_err());
    }

    #[test]
    fn bad_truth_is_named() {
        let mut t = SceneTruth {
            n_objects: 2,
            ..Default::default()
        };
        assert!(t.validate().is_ok());
        t.target = 2;
        assert!(matches!(
            t.validate(),
            Err(Rejection::IndexOutOfRange {
                field: "truth.target",
                ..
            })
        ));
        t.target = 1;
        t.objects[1].colors[1] = 10;
        assert!(matches!(
            t.validate(),
            Err(Rejection::IndexOutOfRange {
                field: "truth.objects.colors",
                ..
            })
        ));
    }
}
