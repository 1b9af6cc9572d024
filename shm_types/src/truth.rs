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

#[cfg(test)]
mod tests {
    use super::*;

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
