//! A synthetic tabletop scene: boxes on a table, one of them the user's target.

use glam::{Vec2, Vec3};
use serde::Deserialize;
use shm_types::{Attribute, MAX_OBJECTS};
use std::path::{Path, PathBuf};

/// The default scene, `sim/scene.toml`.
pub const DEFAULT_SCENE_TOML: &str = include_str!("../scene.toml");

/// Why a scene file was refused.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// Unreadable file.
    #[error("{file}: cannot read: {source}")]
    Read {
        /// The file.
        file: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Not a valid scene.
    #[error("{file}: {message}")]
    Invalid {
        /// The file.
        file: PathBuf,
        /// What is wrong, naming the key.
        message: String,
    },
}

/// The table top.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Table {
    /// Corner with the smallest x and y, base frame, m.
    pub min_m: [f32; 2],
    /// Corner with the largest x and y, base frame, m.
    pub max_m: [f32; 2],
    /// Colour, 8-bit RGB.
    pub rgb: [u8; 3],
}

/// One object: an axis-aligned box standing on the table.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneObject {
    /// Category ("apple").
    pub name: String,
    /// Colour word, one of [`shm_types::COLORS`].
    pub color: String,
    /// Rendered colour, 8-bit RGB.
    pub rgb: [u8; 3],
    /// Centre of the footprint on the table (x, y), base frame, m.
    pub position_m: [f32; 2],
    /// Side lengths (x, y, z), m.
    pub size_m: [f32; 3],
}

impl SceneObject {
    /// Smallest corner of the box, base frame, m.
    pub fn min_corner(&self) -> Vec3 {
        let s = Vec3::from(self.size_m);
        Vec3::new(
            self.position_m[0] - s.x / 2.0,
            self.position_m[1] - s.y / 2.0,
            0.0,
        )
    }

    /// Largest corner of the box, base frame, m.
    pub fn max_corner(&self) -> Vec3 {
        let s = Vec3::from(self.size_m);
        Vec3::new(
            self.position_m[0] + s.x / 2.0,
            self.position_m[1] + s.y / 2.0,
            s.z,
        )
    }

    /// Centre of the box, base frame, m.
    pub fn centre(&self) -> Vec3 {
        (self.min_corner() + self.max_corner()) / 2.0
    }

    /// Index of the colour word in [`shm_types::COLORS`] (checked on load).
    pub fn color_index(&self) -> usize {
        Attribute::Color.value_index(&self.color).unwrap_or(0)
    }
}

/// A scene and the user's intent in it.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// What the user says.
    pub query: String,
    /// Index into `objects` of what the user means.
    pub target: usize,
    /// The table.
    pub table: Table,
    /// The objects.
    pub objects: Vec<SceneObject>,
}

impl Scene {
    /// The objects as the fake gripper sees them: boxes standing on the table (z = 0).
    pub fn graspable_objects(&self) -> Vec<crate::GraspableObject> {
        self.objects
            .iter()
            .map(|o| {
                let s = o.size_m.map(f64::from);
                crate::GraspableObject {
                    centre_in_base_m: [
                        f64::from(o.position_m[0]),
                        f64::from(o.position_m[1]),
                        s[2] / 2.0,
                    ],
                    size_m: s,
                }
            })
            .collect()
    }

    /// The default scene.
    pub fn default_scene() -> Result<Self, SceneError> {
        Self::parse(Path::new("<embedded sim/scene.toml>"), DEFAULT_SCENE_TOML)
    }

    /// Loads a scene file.
    pub fn load(file: &Path) -> Result<Self, SceneError> {
        let text = std::fs::read_to_string(file).map_err(|source| SceneError::Read {
            file: file.to_path_buf(),
            source,
        })?;
        Self::parse(file, &text)
    }

    /// Parses and checks a scene (`file` names it in errors).
    pub fn parse(file: &Path, text: &str) -> Result<Self, SceneError> {
        let invalid = |message: String| SceneError::Invalid {
            file: file.to_path_buf(),
            message,
        };
        let scene: Scene =
            toml::from_str(text).map_err(|e| invalid(e.to_string().trim_end().to_owned()))?;
        if scene.objects.is_empty() || scene.objects.len() > MAX_OBJECTS {
            return Err(invalid(format!(
                "`objects` has {} entries; allowed 1 to {MAX_OBJECTS}",
                scene.objects.len()
            )));
        }
        if scene.target >= scene.objects.len() {
            return Err(invalid(format!(
                "`target` = {} is not an index below {}",
                scene.target,
                scene.objects.len()
            )));
        }
        for (i, o) in scene.objects.iter().enumerate() {
            if Attribute::Color.value_index(&o.color).is_none() {
                return Err(invalid(format!(
                    "`objects[{i}].color` = {:?} is not one of {:?}",
                    o.color,
                    shm_types::COLORS
                )));
            }
            if !o.size_m.iter().chain(&o.position_m).all(|v| v.is_finite())
                || o.size_m.iter().any(|s| *s <= 0.0 || *s > 1.0)
            {
                return Err(invalid(format!(
                    "`objects[{i}]`: sizes must be in (0, 1] m and positions finite"
                )));
            }
        }
        Ok(scene)
    }

    /// The target object.
    pub fn target_object(&self) -> &SceneObject {
        &self.objects[self.target]
    }

    /// Table top as (min, max) corners in the x-y plane, m.
    pub fn table_bounds(&self) -> (Vec2, Vec2) {
        (Vec2::from(self.table.min_m), Vec2::from(self.table.max_m))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_scene_loads() {
        let s = Scene::default_scene().unwrap();
        assert_eq!(s.target_object().name, "apple");
        assert_eq!(s.target_object().color, "green");
        assert!((s.target_object().centre().z - 0.035).abs() < 1e-6);
    }

    #[test]
    fn bad_scenes_name_the_key() {
        let base = DEFAULT_SCENE_TOML.replace("target = 1", "target = 6");
        let e = Scene::parse(Path::new("s.toml"), &base)
            .unwrap_err()
            .to_string();
        assert!(e.contains("`target` = 6"), "{e}");
        let bad = DEFAULT_SCENE_TOML.replace("color = \"blue\"", "color = \"teal\"");
        let e = Scene::parse(Path::new("s.toml"), &bad)
            .unwrap_err()
            .to_string();
        assert!(e.contains("objects[4].color") && e.contains("teal"), "{e}");
    }
}
