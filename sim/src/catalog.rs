//! The catalog of household objects the synthetic world is made of (`sim/catalog.toml`).
//!
//! An entry is a kind of object: the words a person uses for it (category, synonyms,
//! super-category, functions), its colours, and its geometry as primitives in the object frame
//! (origin at the centre of the footprint on the table, z up, x along the object's length).

use serde::Deserialize;
use shm_types::{Attribute, COLORS};
use std::path::Path;

/// The project's catalog, `sim/catalog.toml`.
pub const CATALOG_TOML: &str = include_str!("../catalog.toml");

/// Why a catalog was refused.
pub type CatalogError = crate::FileError;

/// A primitive solid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Primitive {
    /// A ball of diameter min(size).
    Sphere,
    /// An ellipsoid with the size as its axes.
    Ellipsoid,
    /// A cylinder along z with the size's x and y as its footprint (elliptic when they differ).
    Cylinder,
    /// A box.
    Box,
    /// A capsule along x, of diameter min(size y, size z).
    Capsule,
    /// Only the parts (an entry shape, never a part's).
    Compound,
}

/// One primitive of an object, sized and placed as fractions of the object's size.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Part {
    /// The solid.
    pub shape: Primitive,
    /// Size as a fraction of the object's size, per object-frame axis.
    pub size: [f32; 3],
    /// Centre as a fraction of the object's size; z from the table top (0.5: half the height).
    pub at: [f32; 3],
    /// Index into the entry's colours.
    pub color: usize,
}

/// One kind of object.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CatalogEntry {
    /// Unique key ("green apple").
    pub name: String,
    /// What a person calls it ("apple").
    pub category: String,
    /// Other words for the category.
    pub synonyms: Vec<String>,
    /// The family it belongs to ("fruit").
    pub super_category: String,
    /// Verbs a person may ask by ("eat").
    pub functions: Vec<String>,
    /// One or two colour words of [`COLORS`], the dominant first.
    pub colors: Vec<String>,
    /// 8-bit RGB of each colour.
    pub rgb: Vec<[u8; 3]>,
    /// The primitive, or `compound`.
    pub shape: Primitive,
    /// Smallest size (x, y, z), object frame, m.
    pub size_min_m: [f32; 3],
    /// Largest size (x, y, z), object frame, m.
    pub size_max_m: [f32; 3],
    /// Explicit parts; empty: the whole object is one `shape` in colour 0.
    #[serde(default)]
    pub parts: Vec<Part>,
}

impl CatalogEntry {
    /// The object's parts: the explicit ones, or the entry's primitive filling its size.
    pub fn solid_parts(&self) -> Vec<Part> {
        if self.parts.is_empty() {
            vec![Part {
                shape: self.shape,
                size: [1.0; 3],
                at: [0.0, 0.0, 0.5],
                color: 0,
            }]
        } else {
            self.parts.clone()
        }
    }

    /// Indices of the colours in [`COLORS`] (checked on load).
    pub fn color_indices(&self) -> Vec<usize> {
        self.colors
            .iter()
            .map(|c| Attribute::Color.value_index(c).unwrap_or(0))
            .collect()
    }

    /// The size at scale `t` in [0, 1] between the smallest and the largest, m.
    pub fn size_at(&self, t: f32) -> [f32; 3] {
        let t = t.clamp(0.0, 1.0);
        std::array::from_fn(|k| self.size_min_m[k] + t * (self.size_max_m[k] - self.size_min_m[k]))
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CatalogFile {
    object: Vec<CatalogEntry>,
}

/// The catalog.
#[derive(Debug, Clone, PartialEq)]
pub struct Catalog {
    /// The entries, in file order.
    pub entries: Vec<CatalogEntry>,
}

impl Catalog {
    /// The project's catalog.
    pub fn builtin() -> Result<Self, CatalogError> {
        Self::parse(Path::new("<embedded sim/catalog.toml>"), CATALOG_TOML)
    }

    /// Loads a catalog file.
    pub fn load(file: &Path) -> Result<Self, CatalogError> {
        let text = std::fs::read_to_string(file).map_err(CatalogError::io(file))?;
        Self::parse(file, &text)
    }

    /// Parses and checks a catalog (`file` names it in errors).
    pub fn parse(file: &Path, text: &str) -> Result<Self, CatalogError> {
        let invalid = |message: String| CatalogError::invalid(file, message);
        let parsed: CatalogFile =
            toml::from_str(text).map_err(|e| invalid(e.to_string().trim_end().to_owned()))?;
        for (i, e) in parsed.object.iter().enumerate() {
            check_entry(e).map_err(|m| invalid(format!("object[{i}] ({:?}): {m}", e.name)))?;
            if parsed.object[..i].iter().any(|o| o.name == e.name) {
                return Err(invalid(format!("object[{i}]: name {:?} repeats", e.name)));
            }
        }
        if parsed.object.is_empty() {
            return Err(invalid("no [[object]] entries".into()));
        }
        Ok(Self {
            entries: parsed.object,
        })
    }

    /// The entry named `name`.
    pub fn entry(&self, name: &str) -> Option<&CatalogEntry> {
        self.entries.iter().find(|e| e.name == name)
    }

    /// The categories, each once, in first-appearance order.
    pub fn categories(&self) -> Vec<&str> {
        let mut out: Vec<&str> = Vec::new();
        for e in &self.entries {
            if !out.contains(&e.category.as_str()) {
                out.push(&e.category);
            }
        }
        out
    }
}

fn check_entry(e: &CatalogEntry) -> Result<(), String> {
    let word = |w: &str| !w.trim().is_empty() && w == w.to_lowercase();
    if !word(&e.name) || !word(&e.category) || !word(&e.super_category) {
        return Err("name, category and super_category must be non-empty lower-case words".into());
    }
    if let Some(w) = e.synonyms.iter().chain(&e.functions).find(|w| !word(w)) {
        return Err(format!(
            "synonym or function {w:?} is not a lower-case word"
        ));
    }
    if e.colors.is_empty() || e.colors.len() > 2 {
        return Err(format!(
            "`colors` has {} entries; allowed 1 or 2",
            e.colors.len()
        ));
    }
    if let Some(c) = e
        .colors
        .iter()
        .find(|c| Attribute::Color.value_index(c).is_none())
    {
        return Err(format!("colour {c:?} is not one of {COLORS:?}"));
    }
    if e.rgb.len() != e.colors.len() {
        return Err(format!(
            "`rgb` has {} entries for {} colours",
            e.rgb.len(),
            e.colors.len()
        ));
    }
    let sizes = e.size_min_m.iter().zip(&e.size_max_m);
    if sizes
        .clone()
        .any(|(lo, hi)| !(lo.is_finite() && hi.is_finite() && *lo > 0.0 && lo <= hi && *hi <= 0.5))
    {
        return Err("sizes must satisfy 0 < size_min_m <= size_max_m <= 0.5 m per axis".into());
    }
    if e.shape == Primitive::Compound && e.parts.is_empty() {
        return Err("a compound needs `parts`".into());
    }
    for (k, p) in e.parts.iter().enumerate() {
        if p.shape == Primitive::Compound {
            return Err(format!("parts[{k}]: a part is a primitive, not a compound"));
        }
        if p.color >= e.colors.len() {
            return Err(format!("parts[{k}].color = {} has no colour", p.color));
        }
        if !p
            .size
            .iter()
            .all(|s| s.is_finite() && *s > 0.0 && *s <= 1.0)
            || !p.at.iter().all(|a| a.is_finite() && a.abs() <= 1.0)
        {
            return Err(format!(
                "parts[{k}]: size must be in (0, 1] and at in [-1, 1]"
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_builtin_catalog_holds_the_papers_kinds_of_objects() {
        let c = Catalog::builtin().unwrap();
        assert!(c.entries.len() >= 28, "{}", c.entries.len());
        for name in [
            "apple",
            "green apple",
            "coke can",
            "mug",
            "scissors",
            "remote",
        ] {
            assert!(c.entry(name).is_some(), "{name}");
        }
        let coke = c.entry("coke can").unwrap();
        assert!(coke.synonyms.iter().any(|s| s == "cola"));
        assert_eq!(coke.color_indices(), vec![2, 7]);
        assert_eq!(c.entry("mug").unwrap().solid_parts().len(), 2);
        let families: Vec<_> = c
            .entries
            .iter()
            .map(|e| e.super_category.as_str())
            .collect();
        for f in ["fruit", "drink", "container", "tableware", "tool", "toy"] {
            assert!(families.contains(&f), "{f}");
        }
    }

    #[test]
    fn bad_entries_are_named() {
        let bad = CATALOG_TOML.replacen("colors = [\"red\"]", "colors = [\"teal\"]", 1);
        let e = Catalog::parse(Path::new("c.toml"), &bad)
            .unwrap_err()
            .to_string();
        assert!(e.contains("object[0]") && e.contains("teal"), "{e}");
        let bad = CATALOG_TOML.replacen("color = 1 }", "color = 2 }", 1);
        let e = Catalog::parse(Path::new("c.toml"), &bad)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("coke can") && e.contains("parts[1].color"),
            "{e}"
        );
        let bad = CATALOG_TOML.replacen("size_max_m = [0.085", "size_max_m = [0.05", 1);
        let e = Catalog::parse(Path::new("c.toml"), &bad)
            .unwrap_err()
            .to_string();
        assert!(e.contains("size_min_m <= size_max_m"), "{e}");
    }
}
