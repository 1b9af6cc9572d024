//! Grounding results: what perception tells the planner about every candidate object.

use crate::latency::LatencyTrail;
use crate::pose::Pose;
use crate::validate::{Rejection, Validate, count, finite, within};
use crate::vocabulary::{N_COLORS, N_LOCATIONS};
use crate::wire_code::WireCode;
use iceoryx2::prelude::ZeroCopySend;

crate::wire_code! {
    /// Whether the gripper can take an object.
    pub enum GraspStatus {
        /// A collision-free top-down grasp was found.
        Graspable = 0,
        /// Wider than the gripper opens (0.08 m) across every side: point at it, never grasp.
        TooWide = 1,
        /// Every grasp tried collides with a neighbour or the table (and the default: nothing
        /// is graspable until perception says so).
        Blocked = 2,
        /// Too flat for the fingertips, kept clear of the table, to reach its sides.
        TooFlat = 3,
    }
}

impl ObjectGrounding {
    /// Its grasp status; an unknown code reads as not graspable.
    pub fn grasp(&self) -> GraspStatus {
        u8::try_from(self.grasp_status)
            .ok()
            .and_then(|c| GraspStatus::decode("objects.grasp_status", c).ok())
            .unwrap_or(GraspStatus::Blocked)
    }

    /// Whether the planner may grasp it.
    pub fn is_graspable(&self) -> bool {
        self.grasp() == GraspStatus::Graspable
    }
}

/// Most candidate objects one grounding result carries.
pub const MAX_OBJECTS: usize = 32;

/// One candidate object.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct ObjectGrounding {
    /// Perception's identifier of the object, stable across the frames of one episode.
    pub id: u64,
    /// 2D box in the colour image (u_min, v_min, u_max, v_max), pixels.
    pub bbox_px: [f64; 4],
    /// Centre of the object in the colour image (u, v), pixels.
    pub centre_px: [f64; 2],
    /// Centroid of the object's points in the robot base frame, m.
    pub centroid_in_base_m: [f64; 3],
    /// Side lengths of the object's oriented box: along its major footprint axis, across it, and
    /// its height above the table, m.
    pub extent_m: [f64; 3],
    /// Direction of the box's major footprint axis: rotation about the base z axis from base x,
    /// rad, in (-pi/2, pi/2].
    pub yaw_rad: f64,
    /// Top-down grasp: pose of the TCP frame in the base frame at the grasp.
    pub grasp_in_base: Pose,
    /// Width of the object across the fingers at the grasp: the finger distance a successful
    /// grasp stops at (the controller opens wider before the approach), m.
    pub grasp_width_m: f64,
    /// Whether the gripper can take it: a [`GraspStatus`] code.
    pub grasp_status: u32,
    /// Zero; keeps the layout free of implicit padding.
    pub reserved: u32,
    /// Target score s(x | q) of the grounding model for the current query (any real number;
    /// the planner's prior is max(s, 0) normalised).
    pub target_score: f64,
    /// Probability of each colour in [`crate::vocabulary::COLORS`] order, each in [0, 1].
    pub color_prob: [f64; N_COLORS],
    /// Probability of each location in [`crate::vocabulary::LOCATIONS`] order, each in [0, 1].
    pub location_prob: [f64; N_LOCATIONS],
}

impl Default for ObjectGrounding {
    fn default() -> Self {
        Self {
            id: 0,
            bbox_px: [0.0; 4],
            centre_px: [0.0; 2],
            centroid_in_base_m: [0.0; 3],
            extent_m: [0.0; 3],
            yaw_rad: 0.0,
            grasp_in_base: Pose::IDENTITY,
            grasp_width_m: 0.0,
            grasp_status: GraspStatus::Blocked as u32,
            reserved: 0,
            target_score: 0.0,
            color_prob: [0.0; N_COLORS],
            location_prob: [0.0; N_LOCATIONS],
        }
    }
}

/// `angle` (rad) turned by whole half turns into (-pi/2, pi/2]: the direction of an axis that
/// has no sign, as [`ObjectGrounding::yaw_rad`] carries it.
pub fn axis_angle_rad(angle: f64) -> f64 {
    use core::f64::consts::{FRAC_PI_2, PI};
    let a = angle - PI * (angle / PI).round();
    if a <= -FRAC_PI_2 {
        a + PI
    } else if a > FRAC_PI_2 {
        a - PI
    } else {
        a
    }
}

impl ObjectGrounding {
    fn check(&self) -> Result<(), Rejection> {
        finite("objects.bbox_px", &self.bbox_px)?;
        finite("objects.centre_px", &self.centre_px)?;
        finite("objects.centroid_in_base_m", &self.centroid_in_base_m)?;
        within("objects.extent_m", &self.extent_m, 0.0, 10.0)?;
        let half_turn = core::f64::consts::FRAC_PI_2 + 1e-9;
        within("objects.yaw_rad", &[self.yaw_rad], -half_turn, half_turn)?;
        count("objects.reserved", u64::from(self.reserved), 0)?;
        match u8::try_from(self.grasp_status) {
            Ok(code) => GraspStatus::decode("objects.grasp_status", code).map(|_| ())?,
            Err(_) => {
                return Err(Rejection::UnknownCode {
                    field: "objects.grasp_status",
                    value: self.grasp_status,
                });
            }
        }
        self.grasp_in_base.check("objects.grasp_in_base")?;
        within("objects.grasp_width_m", &[self.grasp_width_m], 0.0, 1.0)?;
        finite("objects.target_score", &[self.target_score])?;
        within("objects.color_prob", &self.color_prob, 0.0, 1.0)?;
        within("objects.location_prob", &self.location_prob, 0.0, 1.0)
    }
}

/// Grounding of one query on one frame.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("igrasp.GroundingResult.v4")]
#[repr(C)]
pub struct GroundingResult {
    /// Sequence number of the camera frame grounded.
    pub frame_seq: u64,
    /// The query grounded ([`crate::Query::query_id`]).
    pub query_id: u64,
    /// Colour image size (width, height), pixels; normalises `centre_px`.
    pub image_size_px: [u32; 2],
    /// Number of valid entries in `objects`, at most [`MAX_OBJECTS`].
    pub n_objects: u32,
    /// The [`crate::Query::revision`] grounded.
    pub query_revision: u32,
    /// The candidates; entries at and past `n_objects` are meaningless.
    pub objects: [ObjectGrounding; MAX_OBJECTS],
    /// Pipeline stamps.
    pub trail: LatencyTrail,
    /// The camera's pose in the base frame the objects were placed with (the extrinsics of
    /// the configuration perception runs with); a controller configured otherwise refuses it.
    pub camera_in_base: Pose,
}

impl Default for GroundingResult {
    fn default() -> Self {
        Self {
            frame_seq: 0,
            query_id: 0,
            image_size_px: [640, 480],
            n_objects: 0,
            query_revision: 0,
            objects: [ObjectGrounding::default(); MAX_OBJECTS],
            trail: LatencyTrail::default(),
            camera_in_base: Pose::IDENTITY,
        }
    }
}

impl GroundingResult {
    /// The valid objects (clamped to capacity, so this never panics even on an unvalidated sample).
    pub fn objects(&self) -> &[ObjectGrounding] {
        &self.objects[..(self.n_objects as usize).min(MAX_OBJECTS)]
    }

    /// Appends an object; `false` when full.
    pub fn push(&mut self, object: ObjectGrounding) -> bool {
        let n = self.n_objects as usize;
        if n >= MAX_OBJECTS {
            return false;
        }
        self.objects[n] = object;
        self.n_objects += 1;
        true
    }
}

impl Validate for GroundingResult {
    fn validate(&self) -> Result<(), Rejection> {
        count(
            "grounding.n_objects",
            u64::from(self.n_objects),
            MAX_OBJECTS,
        )?;
        for (field, side) in [
            ("grounding.image_size_px.width", self.image_size_px[0]),
            ("grounding.image_size_px.height", self.image_size_px[1]),
        ] {
            if side == 0 {
                return Err(Rejection::CountOutOfRange {
                    field,
                    value: 0,
                    max: 0,
                });
            }
        }
        for (i, object) in self.objects().iter().enumerate() {
            object.check().map_err(|why| why.at_index(i))?;
        }
        self.camera_in_base.check("grounding.camera_in_base")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_axis_angle_folds_into_the_half_open_half_turn() {
        use core::f64::consts::{FRAC_PI_2, PI};
        for (angle, folded) in [
            (0.3, 0.3),
            (FRAC_PI_2, FRAC_PI_2),
            (-FRAC_PI_2, FRAC_PI_2),
            (PI - 0.2, -0.2),
            (-PI + 0.2, 0.2),
            (2.0 * PI + 0.4, 0.4),
            (-3.0 * PI - 0.4, -0.4),
        ] {
            let a = axis_angle_rad(angle);
            assert!((a - folded).abs() < 1e-12, "{angle} -> {a}, not {folded}");
        }
    }

    #[test]
    fn rejects_too_many_objects_and_bad_numbers() {
        let mut g = GroundingResult::default();
        assert!(g.push(ObjectGrounding::default()) && g.validate().is_ok());
        g.n_objects = MAX_OBJECTS as u32 + 1;
        assert_eq!(g.objects().len(), MAX_OBJECTS);
        assert!(matches!(
            g.validate(),
            Err(Rejection::CountOutOfRange {
                field: "grounding.n_objects",
                value: 33,
                ..
            })
        ));
        g.n_objects = 3;
        g.objects[2].target_score = f64::INFINITY;
        assert_eq!(
            g.validate(),
            Err(Rejection::NonFinite {
                field: "objects.target_score",
                index: 2
            })
        );
        g.objects[2].target_score = 0.2;
        g.objects[1].color_prob[4] = 1.5;
        assert!(matches!(
            g.validate(),
            Err(Rejection::OutOfRange {
                field: "objects.color_prob",
                index: 1,
                ..
            })
        ));
    }

    #[test]
    fn ignores_garbage_past_n_objects() {
        let mut g = GroundingResult::default();
        g.objects[5].target_score = f64::NAN;
        assert!(g.validate().is_ok());
    }

    #[test]
    fn push_stops_at_capacity() {
        let mut g = GroundingResult::default();
        for _ in 0..MAX_OBJECTS {
            assert!(g.push(ObjectGrounding::default()));
        }
        assert!(!g.push(ObjectGrounding::default()));
    }
}
