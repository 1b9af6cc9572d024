//! A synthetic tabletop: objects of the [`Catalog`] standing on a table, one of them the user's
//! target. A scene comes from a file (`sim/scene.toml` is the default) or from a seed.

use crate::catalog::{Catalog, CatalogEntry};
use glam::{Vec2, Vec3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;
use shm_types::MAX_OBJECTS;
use std::path::Path;

/// The default scene, `sim/scene.toml`.
pub const DEFAULT_SCENE_TOML: &str = include_str!("../scene.toml");

/// Why a scene was refused (the scene file, or the catalog it names kinds of).
pub type SceneError = crate::FileError;

/// The table top: a rectangle in the base frame's x-y plane.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Table {
    /// Corner with the smallest x and y, base frame, m.
    pub min_m: [f32; 2],
    /// Corner with the largest x and y, base frame, m.
    pub max_m: [f32; 2],
    /// Height of the top, base frame z, m.
    #[serde(default)]
    pub top_z_m: f32,
    /// Colour, 8-bit RGB.
    pub rgb: [u8; 3],
}

impl Default for Table {
    fn default() -> Self {
        Self {
            min_m: [0.25, -0.45],
            max_m: [0.85, 0.45],
            top_z_m: 0.0,
            rgb: [150, 111, 80],
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ObjectSpec {
    kind: String,
    position_m: [f32; 2],
    #[serde(default)]
    yaw_rad: f32,
    #[serde(default = "half")]
    scale: f32,
}

fn half() -> f32 {
    0.5
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneFile {
    query: String,
    target: usize,
    #[serde(default)]
    table: Table,
    objects: Vec<ObjectSpec>,
}

/// One object standing on the table.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneObject {
    /// Ground-truth identifier, 1-based in scene order (0 is the background in label images).
    pub id: u32,
    /// Its catalog entry.
    pub entry: CatalogEntry,
    /// Centre of the footprint (x, y), base frame, m.
    pub position_m: [f32; 2],
    /// Rotation of the object frame about the base z axis, rad.
    pub yaw_rad: f32,
    /// Size along the object frame's axes (x, y, z), m.
    pub size_m: [f32; 3],
    /// Height of the table top it stands on, base frame z, m.
    pub base_z_m: f32,
}

impl SceneObject {
    /// Category ("apple").
    pub fn category(&self) -> &str {
        &self.entry.category
    }

    /// Index of the dominant colour in [`shm_types::COLORS`].
    pub fn color_index(&self) -> usize {
        self.entry.color_indices()[0]
    }

    /// The dominant colour word.
    pub fn color(&self) -> &str {
        &self.entry.colors[0]
    }

    /// Centre of the object's box, base frame, m.
    pub fn centre(&self) -> Vec3 {
        Vec3::new(
            self.position_m[0],
            self.position_m[1],
            self.base_z_m + self.size_m[2] / 2.0,
        )
    }

    /// The object's frame in the base frame: the footprint centre at the table top, turned by
    /// the yaw about the base z axis.
    pub fn frame(&self) -> parry3d::math::Pose {
        parry3d::math::Pose::from_parts(
            parry3d::math::Vector::new(self.position_m[0], self.position_m[1], self.base_z_m),
            parry3d::math::Rotation::from_rotation_z(self.yaw_rad),
        )
    }

    /// Half the footprint's diagonal: no point of the object is further from its axis, m.
    pub fn footprint_radius_m(&self) -> f32 {
        Vec2::new(self.size_m[0], self.size_m[1]).length() / 2.0
    }

    /// Whether its plan is round (a single sphere, ellipsoid or cylinder), not a box.
    pub fn is_round(&self) -> bool {
        use crate::catalog::Primitive;
        self.entry.solid_parts().len() <= 2
            && self.entry.solid_parts().iter().all(|p| {
                matches!(
                    p.shape,
                    Primitive::Sphere | Primitive::Ellipsoid | Primitive::Cylinder
                )
            })
    }
}

/// How [`Scene::generate`] lays out a scene.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneLayout {
    /// Fewest objects.
    pub min_objects: usize,
    /// Most objects.
    pub max_objects: usize,
    /// The table.
    pub table: Table,
    /// Region the footprint centres are drawn from: (min x, min y), (max x, max y), base frame, m.
    pub region_m: ([f32; 2], [f32; 2]),
    /// Clearance between the footprints of two objects, m.
    pub gap_m: f32,
}

impl Default for SceneLayout {
    fn default() -> Self {
        Self {
            min_objects: 8,
            max_objects: 10,
            table: Table::default(),
            region_m: ([0.33, -0.33], [0.77, 0.33]),
            gap_m: 0.02,
        }
    }
}

/// A scene and the user's intent in it.
#[derive(Debug, Clone, PartialEq)]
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
    /// The scene of `file`, else a random one from `seed`, else the default scene, with the
    /// built-in catalog: what `sim` and `igrasp hil` offer on their command lines.
    pub fn from_file_or_seed(file: Option<&Path>, seed: Option<u64>) -> Result<Self, SceneError> {
        let catalog = crate::Catalog::builtin()?;
        match (file, seed) {
            (Some(f), _) => Self::load(&catalog, f),
            (None, Some(seed)) => Ok(Self::generate(&catalog, &SceneLayout::default(), seed)),
            (None, None) => Self::default_scene(),
        }
    }

    /// The same objects with another intent: the user means `objects[target]` and says `query`
    /// (an evaluation configuration's). Refused when `target` is not an object of the scene.
    pub fn with_intent(mut self, target: usize, query: &str) -> Result<Self, SceneError> {
        if target >= self.objects.len() {
            return Err(SceneError::invalid(
                "<--target>",
                format!(
                    "target {target} is not an object of the scene (it has {})",
                    self.objects.len()
                ),
            ));
        }
        self.target = target;
        self.query = query.to_owned();
        Ok(self)
    }

    /// The default scene with the built-in catalog.
    pub fn default_scene() -> Result<Self, SceneError> {
        Self::parse(
            &Catalog::builtin()?,
            Path::new("<embedded sim/scene.toml>"),
            DEFAULT_SCENE_TOML,
        )
    }

    /// Loads a scene file whose objects are kinds of `catalog`.
    pub fn load(catalog: &Catalog, file: &Path) -> Result<Self, SceneError> {
        let text = std::fs::read_to_string(file).map_err(SceneError::io(file))?;
        Self::parse(catalog, file, &text)
    }

    /// Parses and checks a scene (`file` names it in errors).
    pub fn parse(catalog: &Catalog, file: &Path, text: &str) -> Result<Self, SceneError> {
        let invalid = |message: String| SceneError::invalid(file, message);
        let spec: SceneFile =
            toml::from_str(text).map_err(|e| invalid(e.to_string().trim_end().to_owned()))?;
        if spec.objects.is_empty() || spec.objects.len() > MAX_OBJECTS {
            return Err(invalid(format!(
                "`objects` has {} entries; allowed 1 to {MAX_OBJECTS}",
                spec.objects.len()
            )));
        }
        if spec.target >= spec.objects.len() {
            return Err(invalid(format!(
                "`target` = {} is not an index below {}",
                spec.target,
                spec.objects.len()
            )));
        }
        let t = &spec.table;
        if !(t.min_m.iter().chain(&t.max_m).all(|v| v.is_finite())
            && t.top_z_m.is_finite()
            && t.min_m[0] < t.max_m[0]
            && t.min_m[1] < t.max_m[1])
        {
            return Err(invalid(
                "`table`: min_m must be below max_m, all finite".into(),
            ));
        }
        let mut objects = Vec::with_capacity(spec.objects.len());
        for (i, o) in spec.objects.iter().enumerate() {
            let entry = catalog.entry(&o.kind).ok_or_else(|| {
                invalid(format!(
                    "`objects[{i}].kind` = {:?} is not in the catalog",
                    o.kind
                ))
            })?;
            if !(o.position_m.iter().all(|v| v.is_finite())
                && o.yaw_rad.is_finite()
                && (0.0..=1.0).contains(&o.scale))
            {
                return Err(invalid(format!(
                    "`objects[{i}]`: position and yaw must be finite, scale in [0, 1]"
                )));
            }
            objects.push(SceneObject {
                id: i as u32 + 1,
                entry: entry.clone(),
                position_m: o.position_m,
                yaw_rad: o.yaw_rad,
                size_m: entry.size_at(o.scale),
                base_z_m: t.top_z_m,
            });
        }
        Ok(Self {
            query: spec.query,
            target: spec.target,
            table: spec.table,
            objects,
        })
    }

    /// A random scene: objects drawn from `catalog` (a kind at most twice), sizes, yaws and
    /// non-overlapping positions from `seed`. The target is object 0 and the query "give me
    /// the <category>"; callers that evaluate referring expressions choose their own.
    pub fn generate(catalog: &Catalog, layout: &SceneLayout, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        // At least one object, at most MAX_OBJECTS; an empty region is its corner point.
        let min = layout.min_objects.clamp(1, MAX_OBJECTS);
        let n = rng.random_range(min..=layout.max_objects.clamp(min, MAX_OBJECTS));
        let mut objects: Vec<SceneObject> = Vec::with_capacity(n);
        let (lo, hi) = layout.region_m;
        let coordinate = |rng: &mut ChaCha8Rng, k: usize| {
            if hi[k] > lo[k] {
                rng.random_range(lo[k]..hi[k])
            } else {
                lo[k]
            }
        };
        let mut attempts = 0;
        // The first object always fits; the rest are tried until the table is full.
        while objects.len() < n && attempts < 2000 && !catalog.entries.is_empty() {
            attempts += 1;
            let entry = &catalog.entries[rng.random_range(0..catalog.entries.len())];
            if objects
                .iter()
                .filter(|o| o.entry.name == entry.name)
                .count()
                >= 2
            {
                continue;
            }
            let candidate = SceneObject {
                id: objects.len() as u32 + 1,
                entry: entry.clone(),
                position_m: [coordinate(&mut rng, 0), coordinate(&mut rng, 1)],
                yaw_rad: rng.random_range(-std::f32::consts::PI..std::f32::consts::PI),
                size_m: entry.size_at(rng.random_range(0.0..1.0)),
                base_z_m: layout.table.top_z_m,
            };
            let clear = objects.iter().all(|o| {
                let d = Vec2::from(o.position_m).distance(Vec2::from(candidate.position_m));
                d > o.footprint_radius_m() + candidate.footprint_radius_m() + layout.gap_m
            });
            if clear {
                objects.push(candidate);
            }
        }
        let query = objects.first().map_or("give me that one".to_owned(), |o| {
            format!("give me the {}", o.category())
        });
        Self {
            query,
            target: 0,
            table: layout.table.clone(),
            objects,
        }
    }

    /// The objects as the fake gripper sees them: boxes or elliptic cylinders on the table.
    pub fn graspable_objects(&self) -> Vec<crate::GraspableObject> {
        self.objects
            .iter()
            .map(|o| {
                let c = o.centre();
                crate::GraspableObject {
                    centre_in_base_m: [f64::from(c.x), f64::from(c.y), f64::from(c.z)],
                    size_m: o.size_m.map(f64::from),
                    yaw_rad: f64::from(o.yaw_rad),
                    round: o.is_round(),
                }
            })
            .collect()
    }

    /// The ground truth as it travels on the truth service.
    pub fn truth(&self) -> shm_types::SceneTruth {
        let mut t = shm_types::SceneTruth {
            target: self.target as u32,
            query: shm_types::Text::new(&self.query),
            ..Default::default()
        };
        for (slot, o) in t.objects.iter_mut().zip(&self.objects) {
            let colors = o.entry.color_indices();
            *slot = shm_types::TrueObject {
                position_in_base_m: [
                    f64::from(o.position_m[0]),
                    f64::from(o.position_m[1]),
                    f64::from(o.base_z_m),
                ],
                yaw_rad: f64::from(o.yaw_rad),
                size_m: o.size_m.map(f64::from),
                id: o.id,
                colors: [
                    colors[0] as u8,
                    colors.get(1).map_or(shm_types::NO_COLOR, |c| *c as u8),
                ],
                reserved: [0; 2],
                category: shm_types::Text::new(&o.entry.category),
            };
        }
        t.n_objects = self.objects.len().min(MAX_OBJECTS) as u32;
        t
    }

    /// Every object where the scene puts it.
    pub fn placed(&self) -> Vec<shm_types::PlacedObject> {
        self.objects
            .iter()
            .map(|o| {
                let f = o.frame();
                let (t, r) = (f.translation, f.rotation);
                shm_types::PlacedObject {
                    id: o.id,
                    reserved: 0,
                    position_in_base_m: [t.x, t.y, t.z].map(f64::from),
                    orientation_xyzw: [r.x, r.y, r.z, r.w].map(f64::from),
                }
            })
            .collect()
    }

    /// The ground truth with the objects where `poses` has them (those it names): position of
    /// the object frame and its rotation about the base z axis.
    pub fn truth_at(&self, poses: &[shm_types::PlacedObject]) -> shm_types::SceneTruth {
        let mut t = self.truth();
        let n = t.n_objects as usize;
        for o in &mut t.objects[..n] {
            if let Some(p) = poses.iter().find(|p| p.id == o.id) {
                let [x, y, z, w] = p.orientation_xyzw;
                o.position_in_base_m = p.position_in_base_m;
                o.yaw_rad = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
            }
        }
        t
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

/// How far an object must move, m, or turn, rad, before the camera renders it anew.
const MOVED_M: f64 = 1e-3;
const TURNED_RAD: f64 = 0.01;

/// Whether any object of `after` is more than 1 mm or 0.01 rad from where `before` has it (or
/// `before` lacks it).
pub fn moved(before: &[shm_types::PlacedObject], after: &[shm_types::PlacedObject]) -> bool {
    after.iter().any(|a| {
        let Some(b) = before.iter().find(|b| b.id == a.id) else {
            return true;
        };
        let d = (0..3)
            .map(|k| (a.position_in_base_m[k] - b.position_in_base_m[k]).powi(2))
            .sum::<f64>()
            .sqrt();
        let dot = (0..4)
            .map(|k| a.orientation_xyzw[k] * b.orientation_xyzw[k])
            .sum::<f64>()
            .abs()
            .min(1.0);
        d > MOVED_M || 2.0 * dot.acos() > TURNED_RAD
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_scene_loads() {
        let s = Scene::default_scene().unwrap();
        assert_eq!(s.target_object().category(), "apple");
        assert_eq!(s.target_object().color(), "green");
        let h = s.target_object().size_m[2];
        assert!((s.target_object().centre().z - h / 2.0).abs() < 1e-6);
    }

    #[test]
    fn bad_scenes_name_the_key() {
        let catalog = Catalog::builtin().unwrap();
        let parse = |text: &str| {
            Scene::parse(&catalog, Path::new("s.toml"), text)
                .unwrap_err()
                .to_string()
        };
        let e = parse(&DEFAULT_SCENE_TOML.replace("target = 1", "target = 60"));
        assert!(e.contains("`target` = 60"), "{e}");
        let e = parse(&DEFAULT_SCENE_TOML.replacen("kind = \"pear\"", "kind = \"teapot\"", 1));
        assert!(e.contains("objects[2].kind") && e.contains("teapot"), "{e}");
    }

    #[test]
    fn generated_scenes_are_seeded_and_never_overlap() {
        let catalog = Catalog::builtin().unwrap();
        let layout = SceneLayout::default();
        for seed in 0..20 {
            let s = Scene::generate(&catalog, &layout, seed);
            assert_eq!(s, Scene::generate(&catalog, &layout, seed));
            assert!((8..=10).contains(&s.objects.len()), "seed {seed}");
            for (i, a) in s.objects.iter().enumerate() {
                for b in &s.objects[i + 1..] {
                    let d = Vec2::from(a.position_m).distance(Vec2::from(b.position_m));
                    assert!(
                        d > a.footprint_radius_m() + b.footprint_radius_m(),
                        "seed {seed}"
                    );
                }
            }
        }
        assert_ne!(
            Scene::generate(&catalog, &layout, 1),
            Scene::generate(&catalog, &layout, 2)
        );
    }

    #[test]
    fn a_lifted_object_is_moved_and_the_truth_follows_it() {
        let scene = Scene::default_scene().unwrap();
        let placed = scene.placed();
        assert!(!moved(&placed, &placed));
        let mut lifted = placed.clone();
        lifted[1].position_in_base_m[2] += 0.1;
        let (s, c) = (0.25f64.sin(), 0.25f64.cos());
        lifted[1].orientation_xyzw = [0.0, 0.0, s, c];
        assert!(moved(&placed, &lifted));
        let mut nudged = placed.clone();
        nudged[0].position_in_base_m[0] += 0.0005;
        assert!(!moved(&placed, &nudged));
        let truth = scene.truth_at(&lifted);
        let o = truth.objects()[1];
        assert_eq!(o.position_in_base_m, lifted[1].position_in_base_m);
        assert!((o.yaw_rad - 0.5).abs() < 1e-9, "{}", o.yaw_rad);
        assert_eq!(truth.objects()[0], scene.truth().objects()[0]);
    }
}
