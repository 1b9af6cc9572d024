//! Referring expressions a person would use for an object of a scene, labelled by whether they
//! pick it out alone (unambiguous: Table I's first column) or leave several candidates
//! (ambiguous: category only, family, function, or nothing at all).

use crate::scene::{Scene, SceneObject};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use shm_types::PinholeCamera;

/// How a query refers to its target.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum QueryKind {
    /// "the banana": the only one of its category (or a word only it answers to).
    Category,
    /// "the green apple".
    CategoryColor,
    /// "the apple on the left".
    CategoryLocation,
    /// "the apple next to the cup".
    Relation,
    /// "something to write with", when one object does that.
    Function,
    /// "the apple" with two apples.
    AmbiguousCategory,
    /// "some fruit".
    SuperCategory,
    /// "something to drink", when several do.
    AmbiguousFunction,
    /// "give me that one": no prior.
    NoPrior,
}

impl QueryKind {
    /// Whether the query leaves more than one candidate.
    pub fn is_ambiguous(self) -> bool {
        matches!(
            self,
            Self::AmbiguousCategory | Self::SuperCategory | Self::AmbiguousFunction | Self::NoPrior
        )
    }
}

/// A query about one object.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferringQuery {
    /// What the user says.
    pub text: String,
    /// Index of the target in the scene's objects.
    pub target: usize,
    /// How it refers.
    pub kind: QueryKind,
}

/// The words an object answers to as a subject.
fn names(o: &SceneObject) -> impl Iterator<Item = &str> {
    std::iter::once(o.entry.category.as_str()).chain(o.entry.synonyms.iter().map(String::as_str))
}

/// Image position of an object's centre, normalised to [0, 1].
fn image_position(o: &SceneObject, camera: &PinholeCamera, size: [u32; 2]) -> Option<[f64; 2]> {
    let c = o.centre();
    camera
        .project([f64::from(c.x), f64::from(c.y), f64::from(c.z)])
        .map(|[u, v]| [u / f64::from(size[0]), v / f64::from(size[1])])
}

/// Queries about `scene.objects[target]`: the simplest unambiguous one, when there is one, and
/// an ambiguous one, when the scene allows; words are picked with `seed`.
pub fn queries_for(
    scene: &Scene,
    target: usize,
    camera: &PinholeCamera,
    image_size: [u32; 2],
    seed: u64,
) -> Vec<ReferringQuery> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let t = &scene.objects[target];
    let others: Vec<&SceneObject> = scene
        .objects
        .iter()
        .enumerate()
        .filter(|(k, _)| *k != target)
        .map(|(_, o)| o)
        .collect();
    let same: Vec<&&SceneObject> = others
        .iter()
        .filter(|o| o.entry.category == t.entry.category)
        .collect();
    let mut out = Vec::new();
    let query = |text: String, kind| ReferringQuery { text, target, kind };
    // A word only the target answers to.
    let unique: Vec<&str> = names(t)
        .filter(|w| others.iter().all(|o| names(o).all(|n| n != *w)))
        .collect();
    if !unique.is_empty() {
        let w = unique[rng.random_range(0..unique.len())];
        out.push(query(format!("give me the {w}"), QueryKind::Category));
    } else if same.iter().all(|o| o.color() != t.color()) {
        out.push(query(
            format!("give me the {} {}", t.color(), t.entry.category),
            QueryKind::CategoryColor,
        ));
    } else if let Some(side) = side_of(t, &same, camera, image_size) {
        out.push(query(
            format!("the {} on the {side}", t.entry.category),
            QueryKind::CategoryLocation,
        ));
    } else if let Some(anchor) = anchor_of(t, &others, &same) {
        out.push(query(
            format!("the {} next to the {anchor}", t.entry.category),
            QueryKind::Relation,
        ));
    }
    let sharing = |f: &str| {
        others
            .iter()
            .filter(|o| o.entry.functions.iter().any(|g| g == f))
            .count()
    };
    if let Some(f) = t.entry.functions.iter().find(|f| sharing(f) == 0)
        && unique.is_empty()
        && out.is_empty()
    {
        out.push(query(format!("something to {f}"), QueryKind::Function));
    }
    // Ambiguous ones.
    if !same.is_empty() {
        out.push(query(
            format!("give me the {}", t.entry.category),
            QueryKind::AmbiguousCategory,
        ));
    } else if others
        .iter()
        .any(|o| o.entry.super_category == t.entry.super_category)
    {
        out.push(query(
            format!("give me some {}", t.entry.super_category),
            QueryKind::SuperCategory,
        ));
    } else if let Some(f) = t.entry.functions.iter().find(|f| sharing(f) > 0) {
        out.push(query(
            format!("something to {f}"),
            QueryKind::AmbiguousFunction,
        ));
    } else {
        out.push(query("give me that one".into(), QueryKind::NoPrior));
    }
    out
}

/// "left" or "right" when the target is in that third of the image, clear of its borders, and
/// no other object of its category is.
fn side_of(
    t: &SceneObject,
    same: &[&&SceneObject],
    camera: &PinholeCamera,
    size: [u32; 2],
) -> Option<&'static str> {
    let [u, _] = image_position(t, camera, size)?;
    let third = |u: f64| (u * 3.0).floor().clamp(0.0, 2.0) as usize;
    let clear = ((u * 3.0).fract() - 0.5).abs() < 0.35;
    let col = third(u);
    if !clear || col == 1 {
        return None;
    }
    let alone = same
        .iter()
        .all(|o| image_position(o, camera, size).is_some_and(|[ou, _]| third(ou) != col));
    alone.then_some(if col == 0 { "left" } else { "right" })
}

/// A neighbour of unique category near the target and much nearer it than any other object of
/// the target's category.
fn anchor_of<'a>(
    t: &SceneObject,
    others: &[&'a SceneObject],
    same: &[&&SceneObject],
) -> Option<&'a str> {
    let d =
        |a: &SceneObject, b: &SceneObject| a.centre().truncate().distance(b.centre().truncate());
    let (anchor, dist) = others
        .iter()
        .filter(|o| o.entry.category != t.entry.category)
        .filter(|o| {
            others
                .iter()
                .filter(|p| p.entry.category == o.entry.category)
                .count()
                == 1
        })
        .map(|o| (*o, d(t, o)))
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    let nearest_rival = same
        .iter()
        .map(|o| d(o, anchor))
        .fold(f32::INFINITY, f32::min);
    (dist < 0.2 && dist < 0.6 * nearest_rival).then_some(anchor.entry.category.as_str())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Scene, frame_header};
    use igrasp_config::Config;

    #[test]
    fn the_default_scene_gets_the_papers_kinds_of_query() {
        let scene = Scene::default_scene().unwrap();
        let header = frame_header(&Config::defaults().unwrap().camera);
        let camera = PinholeCamera::of(&header);
        let q = queries_for(&scene, 1, &camera, [header.width, header.height], 1);
        assert_eq!(q[0].text, "give me the green apple");
        assert_eq!(q[0].kind, QueryKind::CategoryColor);
        assert_eq!(q.last().unwrap().text, "give me the apple");
        assert!(q.last().unwrap().kind.is_ambiguous());
        let q = queries_for(&scene, 3, &camera, [header.width, header.height], 1);
        assert_eq!(q[0].kind, QueryKind::Category, "{q:?}");
        assert!(q[0].text.ends_with("banana") || q[0].text.ends_with("bananas"));
        assert_eq!(q[1].text, "give me some fruit");
    }
}
