//! Pieces shared by the belief-tree searches: the branch rule and tie-breaking.
//!
//! The searches carry *unnormalised* beliefs: a child after answer o is `p(o | x, a) * beta`,
//! whose mass is `p(o | b, a)` times the parent's. The value of an unnormalised belief of mass Z
//! is Z times the value of its normalisation, so `sum_o p(o | b, a) V(b'_o)` is the sum of the
//! children's values and no division happens inside the tree.

use crate::belief::MIN_NORMALISER;
use shm_types::MAX_OBJECTS;

/// An unnormalised belief and its mass.
pub type Beta = [f64; MAX_OBJECTS];

/// A later action in the preference order must beat an earlier one by more than this to be
/// chosen: values equal up to rounding count as a tie.
pub const TIE_TOLERANCE: f64 = 1e-12;

/// The contribution of one answer to a question's value: `p(o | b, a) V(b'_o, d)` in
/// unnormalised form. Answers with p(o | b, a) = 0 are left out; when the normaliser is below
/// [`MIN_NORMALISER`] the update is refused, so the child keeps the parent's belief.
#[inline]
pub fn branch(
    parent: &Beta,
    parent_mass: f64,
    child: &Beta,
    child_mass: f64,
    value: impl Fn(&Beta, f64) -> f64,
) -> f64 {
    branch_value(
        parent_mass,
        child_mass,
        || value(parent, parent_mass),
        || value(child, child_mass),
    )
}

/// The branch rule itself, for searches that value their beliefs their own way:
/// `child_value()` for an answer of mass `child_mass`, nothing for an impossible answer, and
/// `child_mass / parent_mass * parent_value()` (the parent's belief kept) when the update is
/// refused. Each closure runs only when its value is used.
#[inline]
pub fn branch_value(
    parent_mass: f64,
    child_mass: f64,
    parent_value: impl FnOnce() -> f64,
    child_value: impl FnOnce() -> f64,
) -> f64 {
    if child_mass.is_nan() || child_mass <= 0.0 {
        return 0.0;
    }
    if child_mass < MIN_NORMALISER * parent_mass {
        return child_mass / parent_mass * parent_value();
    }
    child_value()
}

/// `child[x] = w[x] * parent[x]` for x < n; returns the child's mass.
#[inline]
pub fn weigh(parent: &Beta, n: usize, w: impl Fn(usize) -> f64, child: &mut Beta) -> f64 {
    let mut mass = 0.0;
    for x in 0..n {
        child[x] = w(x) * parent[x];
        mass += child[x];
    }
    mass
}

/// [`weigh`], also returning the child's largest entry and its index (lowest on ties, as
/// [`crate::model::argmax`]): (mass, x_b, max).
#[inline]
pub fn weigh_argmax(
    parent: &Beta,
    n: usize,
    w: impl Fn(usize) -> f64,
    child: &mut Beta,
) -> (f64, usize, f64) {
    let mut mass = 0.0;
    let (mut xb, mut max) = (0, f64::NEG_INFINITY);
    for x in 0..n {
        let c = w(x) * parent[x];
        child[x] = c;
        mass += c;
        if c > max {
            (xb, max) = (x, c);
        }
    }
    (mass, xb, max)
}

/// The mass and the largest entry of `w[x] * parent[x]` over x < n, without storing the child:
/// all a leaf's value needs. The same products, sum and comparison as [`weigh`] followed by
/// [`crate::model::argmax`], so the result is bit for bit what the stored child gives.
#[inline]
pub fn mass_and_max(parent: &Beta, n: usize, w: impl Fn(usize) -> f64) -> (f64, f64) {
    let mut mass = 0.0;
    let mut max = f64::NEG_INFINITY;
    for (x, &p) in parent[..n].iter().enumerate() {
        let c = w(x) * p;
        mass += c;
        if c > max {
            max = c;
        }
    }
    (mass, max)
}

/// Keeps the first-preferred of equally good candidates: feed candidates in preference order.
#[derive(Debug, Clone, Copy)]
pub struct Best<A> {
    /// The chosen candidate and its value.
    pub choice: Option<(A, f64)>,
}

impl<A: Copy> Best<A> {
    /// No candidate yet.
    pub fn new() -> Self {
        Self { choice: None }
    }

    /// Offers a candidate; it wins only if strictly better beyond [`TIE_TOLERANCE`].
    #[inline]
    pub fn offer(&mut self, action: A, value: f64) {
        match self.choice {
            Some((_, best)) if value <= best + TIE_TOLERANCE => {}
            _ => self.choice = Some((action, value)),
        }
    }
}

impl<A: Copy> Default for Best<A> {
    fn default() -> Self {
        Self::new()
    }
}
