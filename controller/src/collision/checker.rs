//! Is a configuration, or a whole planned motion, free of collisions? Checked with parry3d
//! distance queries between the arm's primitives (padded by the configured margin): the table
//! top, the other bodies of the arm (not the neighbouring ones), the objects of the scene and
//! an object held in the hand; and every link's shape against the workspace box. A motion is
//! checked at samples between which no point of the arm moves further than the configured
//! step (a bound from the joint steps and each joint's reach, [`CollisionChecker::sweep_m`]),
//! which a margin of at least half the step covers.

use super::geometry::{LinkShape, link_shapes};
use crate::motion::{GripperMove, Segment, Task};
use igrasp_config::WorkspaceConfig;
use nalgebra::Isometry3;
use parry3d::math::{Pose, Rotation, Vector};
use parry3d::query;
use parry3d::shape::{Cuboid, Shape, SharedShape};
use robot_model::{ArmChain, DOF, ModelError, PANDA};

/// An object to keep clear of: a box in the base frame, turned about the base z axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obstacle {
    /// Perception's object id.
    pub id: u64,
    /// Centre, base frame, m.
    pub centre_in_base_m: [f64; 3],
    /// Side lengths along the box's own axes (x turned by `yaw_rad`), m.
    pub extent_m: [f64; 3],
    /// Rotation of the box about the base z axis, rad.
    pub yaw_rad: f64,
}

impl Obstacle {
    /// The box's pose in the base frame.
    pub fn pose_in_base(&self) -> Isometry3<f64> {
        let c = self.centre_in_base_m;
        Isometry3::new(
            nalgebra::Vector3::new(c[0], c[1], c[2]),
            nalgebra::Vector3::z() * self.yaw_rad,
        )
    }
}

/// An object in the hand, carried with the TCP: a box of perception's extent where it was when
/// the fingers closed on it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeldObject {
    /// Perception's id of the object when it was grasped.
    pub id: u64,
    /// The box's pose in the TCP frame.
    pub in_tcp: Isometry3<f64>,
    /// Its side lengths, m.
    pub extent_m: [f64; 3],
}

impl HeldObject {
    /// `object`, grasped with the TCP at `tcp_in_base` (base frame).
    pub fn grasped(object: &Obstacle, tcp_in_base: &Isometry3<f64>) -> Self {
        Self {
            id: object.id,
            in_tcp: tcp_in_base.inverse() * object.pose_in_base(),
            extent_m: object.extent_m,
        }
    }
}

/// What a configuration is checked against beside the table and the arm itself.
#[derive(Debug, Clone, Copy, Default)]
pub struct Surroundings<'a> {
    /// The scene's objects.
    pub obstacles: &'a [Obstacle],
    /// The object a grasp is for, from its approach until the fingers close: the fingers must
    /// reach it and are not checked against it; the hand (the last body's other shapes) is,
    /// without the padding (the grasp depth keeps its underside 9 mm off the object's top);
    /// the rest of the arm is, padded.
    pub target: Option<u64>,
    /// The object between the closed fingers and lifted off the table: it moves with the hand
    /// and is no obstacle (nor is it checked: it starts on the table).
    pub in_fingers: Option<u64>,
    /// The object in the hand, carried with it (no obstacle to itself; the arm still keeps
    /// clear of where an obstacle of its id stands: a missed grasp left it there).
    pub held: Option<&'a HeldObject>,
}

/// What a configuration runs into.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Contact {
    /// Two links of the arm.
    #[error("{a} collides with {b}")]
    SelfCollision {
        /// One link.
        a: String,
        /// The other.
        b: String,
    },
    /// A link and the table.
    #[error("{link} collides with the table")]
    Table {
        /// The link.
        link: String,
    },
    /// A link and an object.
    #[error("{link} collides with object {object}")]
    Object {
        /// The link.
        link: String,
        /// The object's id.
        object: u64,
    },
    /// The object in the hand and something else.
    #[error("the object in the hand (object {held}) collides with {what}")]
    Held {
        /// The held object's id.
        held: u64,
        /// What it runs into ("the table", "object 7", "panda_link3").
        what: String,
    },
    /// The TCP leaves the workspace box.
    #[error("the TCP at ({:.3}, {:.3}, {:.3}) m leaves the workspace box", .tcp_in_base_m[0], .tcp_in_base_m[1], .tcp_in_base_m[2])]
    Workspace {
        /// Where the TCP is, base frame, m.
        tcp_in_base_m: [f64; 3],
    },
    /// A link's shape leaves the workspace box.
    #[error("{link} leaves the workspace box")]
    LinkOutside {
        /// The link.
        link: String,
    },
}

/// The arm's shapes and the fixed world around it.
pub struct CollisionChecker {
    chain: ArmChain,
    shapes: Vec<LinkShape>,
    /// Pairs of `shapes` indices checked against each other.
    self_pairs: Vec<(usize, usize)>,
    table: (Pose, SharedShape),
    workspace: WorkspaceConfig,
    /// Per joint, how far any point of the arm beyond it (shapes and TCP) can be from its axis,
    /// m: a joint turning by d rad moves none of them further than this times d.
    reach_m: [f64; DOF],
    /// Per joint, a bound on the distance of the last body's origin from its axis, m.
    to_last_body_m: [f64; DOF],
}

/// parry's pose of an nalgebra isometry (f64 -> f32).
fn to_pose(iso: &Isometry3<f64>) -> Pose {
    let t = iso.translation.vector;
    let r = iso.rotation;
    Pose::from_parts(
        Vector::new(t.x as f32, t.y as f32, t.z as f32),
        Rotation::from_xyzw(r.i as f32, r.j as f32, r.k as f32, r.w as f32),
    )
}

/// A box of side lengths `extent_m`, m.
fn cuboid(extent_m: [f64; 3]) -> Cuboid {
    let half = |v: f64| (v / 2.0).max(1e-4) as f32;
    Cuboid::new(Vector::new(
        half(extent_m[0]),
        half(extent_m[1]),
        half(extent_m[2]),
    ))
}

/// The length of joint `k`'s offset from the body before it, m.
fn offset_m(chain: &ArmChain, k: usize) -> f64 {
    chain.joints[k].origin.translation.vector.norm()
}

/// For each joint, a bound on the distance of the last body's origin from its axis, m.
fn to_last_body_of(chain: &ArmChain) -> [f64; DOF] {
    core::array::from_fn(|i| (i + 1..DOF).map(|k| offset_m(chain, k)).sum())
}

/// For each joint, a bound on the distance of every point beyond it from its axis, m: the
/// lengths of the chain's offsets from the joint on, plus the farthest shape or TCP point.
fn reach_of(chain: &ArmChain, shapes: &[LinkShape]) -> [f64; DOF] {
    let offset = |k: usize| offset_m(chain, k);
    // Distance of the farthest point on body b (1-based) from its own frame's origin, m.
    let mut farthest = [0.0f64; DOF + 1];
    for s in shapes.iter().filter(|s| s.body >= 1) {
        let sphere = s.shape.compute_local_bounding_sphere();
        let r = s.in_body.translation.vector.norm()
            + f64::from(sphere.center.length())
            + f64::from(sphere.radius);
        farthest[s.body] = farthest[s.body].max(r);
    }
    farthest[DOF] = farthest[DOF].max(chain.tcp.translation.vector.norm());
    core::array::from_fn(|i| {
        // Joint i moves bodies i+1.. (1-based); its axis passes through body i+1's origin.
        (i + 1..=DOF)
            .map(|b| (i + 1..b).map(offset).sum::<f64>() + farthest[b])
            .fold(0.0, f64::max)
    })
}

impl CollisionChecker {
    /// The checker of `chain`, whose URDF is `urdf`, in `workspace`.
    pub fn new(
        chain: &ArmChain,
        urdf: &str,
        workspace: &WorkspaceConfig,
    ) -> Result<Self, ModelError> {
        let shapes = link_shapes(urdf, chain)?;
        let reach_m = reach_of(chain, &shapes);
        let to_last_body_m = to_last_body_of(chain);
        // Neighbouring bodies touch by construction; pairs that touch in the ready pose are
        // part of the arm's shape, not a collision (as MoveIt's "default" disabled pairs).
        let mut checker = Self {
            chain: chain.clone(),
            shapes,
            self_pairs: Vec::new(),
            table: (
                Pose::from_translation(Vector::new(0.0, 0.0, workspace.table_top_z_m as f32 - 1.0)),
                SharedShape::new(Cuboid::new(Vector::new(10.0, 10.0, 1.0))),
            ),
            workspace: workspace.clone(),
            reach_m,
            to_last_body_m,
        };
        let ready = checker.poses(&PANDA.ready_q_rad);
        for a in 0..checker.shapes.len() {
            for b in a + 1..checker.shapes.len() {
                let (ba, bb) = (checker.shapes[a].body, checker.shapes[b].body);
                if ba.abs_diff(bb) < 2 {
                    continue;
                }
                if checker.close(a, &ready[a], b, &ready[b]) {
                    continue;
                }
                checker.self_pairs.push((a, b));
            }
        }
        Ok(checker)
    }

    /// Pairs of links checked for self-collision.
    pub fn self_pairs(&self) -> impl Iterator<Item = (&str, &str)> {
        self.self_pairs
            .iter()
            .map(|&(a, b)| (self.shapes[a].link.as_str(), self.shapes[b].link.as_str()))
    }

    /// A bound on how far any point of the arm, and of `held` in its hand, moves between
    /// configurations `a` and `b` along the joint-space line between them, m (each joint's
    /// step times its reach).
    pub fn sweep_m(&self, a: &[f64; DOF], b: &[f64; DOF], held: Option<&HeldObject>) -> f64 {
        // The held box's farthest point from the last body's origin, m.
        let held_m = held.map_or(0.0, |h| {
            let half_diagonal = 0.5 * h.extent_m.iter().map(|e| e * e).sum::<f64>().sqrt();
            self.chain.tcp.translation.vector.norm()
                + h.in_tcp.translation.vector.norm()
                + half_diagonal
        });
        (0..DOF)
            .map(|i| {
                let reach = self.reach_m[i].max(self.to_last_body_m[i] + held_m);
                (b[i] - a[i]).abs() * reach
            })
            .sum()
    }

    fn poses(&self, q: &[f64; DOF]) -> Vec<Pose> {
        let frames = self.chain.forward(q);
        self.shapes
            .iter()
            .map(|s| {
                let body = if s.body == 0 {
                    Isometry3::identity()
                } else {
                    frames.links[s.body - 1]
                };
                to_pose(&(body * s.in_body))
            })
            .collect()
    }

    fn close(&self, a: usize, pa: &Pose, b: usize, pb: &Pose) -> bool {
        let margin = self.workspace.collision_margin_m as f32;
        query::distance(
            pa,
            self.shapes[a].shape.as_ref(),
            pb,
            self.shapes[b].shape.as_ref(),
        )
        .map_or(true, |d| d.distance < margin)
    }

    /// Checks one configuration against the table, itself, `obstacles` and the workspace.
    pub fn check(&self, q: &[f64; DOF], obstacles: &[Obstacle]) -> Result<(), Contact> {
        let around = Surroundings {
            obstacles,
            ..Default::default()
        };
        self.check_in(q, &around)
    }

    /// Checks one configuration against the table, itself, `around` and the workspace.
    pub fn check_in(&self, q: &[f64; DOF], around: &Surroundings<'_>) -> Result<(), Contact> {
        let frames = self.chain.forward(q);
        let tcp = frames.tcp.translation.vector;
        let (lo, hi) = (self.workspace.box_min_m, self.workspace.box_max_m);
        if (0..3).any(|i| tcp[i] < lo[i] || tcp[i] > hi[i]) {
            return Err(Contact::Workspace {
                tcp_in_base_m: [tcp.x, tcp.y, tcp.z],
            });
        }
        let poses = self.poses(q);
        let margin = self.workspace.collision_margin_m as f32;
        for (i, s) in self.shapes.iter().enumerate() {
            // The base and the first link stand on the table.
            if s.body >= 2 {
                let d = query::distance(
                    &poses[i],
                    s.shape.as_ref(),
                    &self.table.0,
                    self.table.1.as_ref(),
                );
                if d.map_or(true, |d| d.distance < margin) {
                    return Err(Contact::Table {
                        link: s.link.clone(),
                    });
                }
            }
        }
        for &(a, b) in &self.self_pairs {
            if self.close(a, &poses[a], b, &poses[b]) {
                return Err(Contact::SelfCollision {
                    a: self.shapes[a].link.clone(),
                    b: self.shapes[b].link.clone(),
                });
            }
        }
        for o in around
            .obstacles
            .iter()
            .filter(|o| around.in_fingers != Some(o.id))
        {
            let pose = to_pose(&o.pose_in_base());
            let cuboid = cuboid(o.extent_m);
            let target = around.target == Some(o.id);
            for (i, s) in self.shapes.iter().enumerate().filter(|(_, s)| s.body >= 1) {
                // The fingers reach the object a grasp is for; the hand comes within the grasp
                // depth of its top, unpadded.
                if target && s.finger {
                    continue;
                }
                // Unpadded: touching (or nearer than a tenth of a millimetre) is a collision.
                let hand = s.body == DOF;
                let padding = if target && hand { 1e-4 } else { margin };
                let d = query::distance(&poses[i], s.shape.as_ref(), &pose, &cuboid);
                if d.map_or(true, |d| d.distance < padding) {
                    return Err(Contact::Object {
                        link: s.link.clone(),
                        object: o.id,
                    });
                }
            }
        }
        if let Some(held) = around.held {
            self.check_held(held, &frames.tcp, &poses, around.obstacles)?;
        }
        // Last: what runs into something is named by what it runs into.
        for (i, s) in self.shapes.iter().enumerate() {
            let aabb = s.shape.compute_aabb(&poses[i]);
            let outside =
                (0..3).any(|k| f64::from(aabb.mins[k]) < lo[k] || f64::from(aabb.maxs[k]) > hi[k]);
            if outside {
                return Err(Contact::LinkOutside {
                    link: s.link.clone(),
                });
            }
        }
        Ok(())
    }

    /// The object in the hand against the table, the scene's other objects and the links
    /// that do not carry it (those of the last body hold it).
    fn check_held(
        &self,
        held: &HeldObject,
        tcp: &Isometry3<f64>,
        poses: &[Pose],
        obstacles: &[Obstacle],
    ) -> Result<(), Contact> {
        let margin = self.workspace.collision_margin_m as f32;
        let pose = to_pose(&(tcp * held.in_tcp));
        let shape = cuboid(held.extent_m);
        let hit = |what: String| Contact::Held {
            held: held.id,
            what,
        };
        let near = |p: &Pose, other: &dyn Shape| {
            query::distance(&pose, &shape, p, other).map_or(true, |d| d.distance < margin)
        };
        if near(&self.table.0, self.table.1.as_ref()) {
            return Err(hit("the table".into()));
        }
        for o in obstacles.iter().filter(|o| o.id != held.id) {
            if near(&to_pose(&o.pose_in_base()), &cuboid(o.extent_m)) {
                return Err(hit(format!("object {}", o.id)));
            }
        }
        for (i, s) in self.shapes.iter().enumerate().filter(|(_, s)| s.body < DOF) {
            if near(&poses[i], s.shape.as_ref()) {
                return Err(hit(s.link.clone()));
            }
        }
        Ok(())
    }

    /// Checks every segment of `task`, at samples no further apart than the configured steps.
    /// Returns the first contact and the segment (0-based) it is in.
    ///
    /// `grasped` names the obstacle a grasp is for: from the approach (the task's first
    /// straight line) until the fingers close, the fingers must reach it and are spared, the
    /// hand comes within the grasp depth of it unpadded, and every other link keeps clear of
    /// it; the moves before keep clear of it like of any other. From the close to the end of
    /// the lift (the next straight line) it is in the fingers; after the lift it is carried
    /// where the close held it, and checked, while the arm keeps clear of where it stood (a
    /// missed grasp retreats and leaves it there). `held` is the object in the hand, carried
    /// until the task's first gripper action (which lets go of it).
    pub fn check_task(
        &self,
        task: &Task,
        obstacles: &[Obstacle],
        grasped: Option<u64>,
        held: Option<&HeldObject>,
    ) -> Result<(), (usize, Contact)> {
        let segments = task.segments();
        let approach = grasped
            .and_then(|_| segments.iter().position(|s| matches!(s, Segment::Line(_))))
            .unwrap_or(usize::MAX);
        let released = segments
            .iter()
            .position(|s| matches!(s, Segment::Gripper { .. }))
            .unwrap_or(usize::MAX);
        let close = segments
            .iter()
            .position(|s| {
                matches!(
                    s,
                    Segment::Gripper {
                        command: GripperMove::Grasp { .. },
                        ..
                    }
                )
            })
            .filter(|_| grasped.is_some())
            .unwrap_or(usize::MAX);
        let lifted = segments
            .iter()
            .enumerate()
            .skip(close.saturating_add(1))
            .find(|(_, s)| matches!(s, Segment::Line(_)))
            .map_or(close, |(k, _)| k);
        let carried = match (grasped, segments.get(close)) {
            (Some(id), Some(Segment::Gripper { q, .. })) => obstacles
                .iter()
                .find(|o| o.id == id)
                .map(|o| HeldObject::grasped(o, &self.chain.forward(q).tcp)),
            _ => None,
        };
        let around = |k: usize| Surroundings {
            obstacles,
            target: grasped.filter(|_| k >= approach && k < close),
            in_fingers: grasped.filter(|_| k >= close && k <= lifted),
            held: if k < released {
                held
            } else if k > lifted {
                carried.as_ref()
            } else {
                None
            },
        };
        // Where each segment ends first: a goal outside the workspace is named as such, not as
        // whatever the way there runs into.
        for (k, segment) in segments.iter().enumerate() {
            self.check_in(&segment.goal(), &around(k))
                .map_err(|c| (k, c))?;
        }
        for (k, segment) in segments.iter().enumerate() {
            self.check_segment(segment, &around(k))
                .map_err(|c| (k, c))?;
        }
        Ok(())
    }

    fn check_segment(&self, segment: &Segment, around: &Surroundings<'_>) -> Result<(), Contact> {
        let step_m = self.workspace.check_step_m;
        let step_rad = self.workspace.check_step_rad;
        match segment {
            Segment::Joint(j) => {
                let (start, goal) = (segment.start(), j.goal());
                let widest = (0..DOF)
                    .map(|i| (goal[i] - start[i]).abs())
                    .fold(0.0, f64::max);
                let steps =
                    (widest / step_rad).max(self.sweep_m(&start, &goal, around.held) / step_m);
                let n = steps.ceil().max(1.0) as usize;
                self.check_in(&start, around)?;
                for k in 1..=n {
                    let s = k as f64 / n as f64;
                    let q: [f64; DOF] =
                        core::array::from_fn(|i| start[i] + (goal[i] - start[i]) * s);
                    self.check_in(&q, around)?;
                }
                Ok(())
            }
            Segment::Line(l) => {
                let samples = l.samples();
                let mut last = samples[0];
                self.check_in(&last, around)?;
                for (k, q) in samples.iter().enumerate().skip(1) {
                    let joint_step = (0..DOF).map(|i| (q[i] - last[i]).abs()).fold(0.0, f64::max);
                    let far =
                        joint_step >= step_rad || self.sweep_m(&last, q, around.held) >= step_m;
                    if far || k == samples.len() - 1 {
                        self.check_in(q, around)?;
                        last = *q;
                    }
                }
                Ok(())
            }
            Segment::Gripper { q, .. }
            | Segment::AwaitOpen { q, .. }
            | Segment::CheckGrasp { q, .. }
            | Segment::Weigh { q, .. } => self.check_in(q, around),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use igrasp_config::Config;
    use robot_model::PANDA;

    fn checker() -> CollisionChecker {
        CollisionChecker::new(
            &PANDA.chain().unwrap(),
            PANDA.urdf,
            &Config::defaults().unwrap().workspace,
        )
        .unwrap()
    }

    #[test]
    fn the_ready_pose_is_free_and_far_links_are_checked_against_each_other() {
        let c = checker();
        assert_eq!(c.check(&PANDA.ready_q_rad, &[]), Ok(()));
        let pairs: Vec<_> = c.self_pairs().collect();
        assert!(pairs.contains(&("panda_link1", "panda_hand")), "{pairs:?}");
        assert!(pairs.len() > 10, "{pairs:?}");
    }

    #[test]
    fn a_hand_below_the_table_top_is_a_table_collision() {
        let c = checker();
        let mut q = PANDA.ready_q_rad;
        q[1] = 1.2; // shoulder forward and down: the hand goes into the table
        assert!(
            matches!(c.check(&q, &[]), Err(Contact::Table { .. })),
            "{:?}",
            c.check(&q, &[])
        );
    }

    #[test]
    fn an_elbow_folded_onto_the_base_is_a_self_collision() {
        let c = checker();
        let q = [0.0, -1.76, 0.0, -3.07, 0.0, 0.5, 0.8];
        assert!(
            matches!(
                c.check(&q, &[]),
                Err(Contact::SelfCollision { .. } | Contact::Table { .. })
            ),
            "{:?}",
            c.check(&q, &[])
        );
    }

    #[test]
    fn an_object_under_the_hand_is_a_collision_with_its_id() {
        let c = checker();
        let tcp = PANDA
            .chain()
            .unwrap()
            .forward(&PANDA.ready_q_rad)
            .tcp
            .translation
            .vector;
        // An object 6 cm wide fits between the open fingers; a 20 cm one does not.
        let mut box_under = Obstacle {
            id: 7,
            centre_in_base_m: [tcp.x, tcp.y, tcp.z - 0.02],
            extent_m: [0.06, 0.06, 0.06],
            yaw_rad: 0.0,
        };
        assert_eq!(c.check(&PANDA.ready_q_rad, &[box_under]), Ok(()));
        // A long thin object fits between the fingers along one direction only: its yaw counts.
        let mut thin = Obstacle {
            extent_m: [0.2, 0.03, 0.06],
            ..box_under
        };
        let along = c.check(&PANDA.ready_q_rad, &[thin]).is_ok();
        thin.yaw_rad = std::f64::consts::FRAC_PI_2;
        let across = c.check(&PANDA.ready_q_rad, &[thin]).is_ok();
        assert!(along != across, "along {along}, across {across}");
        box_under.extent_m = [0.2, 0.2, 0.06];
        assert!(matches!(
            c.check(&PANDA.ready_q_rad, &[box_under]),
            Err(Contact::Object { object: 7, .. })
        ));
    }

    #[test]
    fn the_sweep_bound_bounds_how_far_every_point_of_the_arm_moves() {
        use rand::{RngExt, SeedableRng};
        let c = checker();
        let chain = PANDA.chain().unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let points = |q: &[f64; DOF]| -> Vec<nalgebra::Vector3<f64>> {
            let f = chain.forward(q);
            let mut p: Vec<_> = c
                .shapes
                .iter()
                .filter(|s| s.body >= 1)
                .map(|s| (f.links[s.body - 1] * s.in_body).translation.vector)
                .collect();
            p.push(f.tcp.translation.vector);
            p
        };
        for _ in 0..500 {
            let a: [f64; DOF] = core::array::from_fn(|i| {
                let j = &chain.joints[i];
                rng.random_range(j.lower..j.upper)
            });
            let b: [f64; DOF] = core::array::from_fn(|i| a[i] + rng.random_range(-0.05..0.05));
            let moved = points(&a)
                .iter()
                .zip(points(&b))
                .map(|(p, q)| (p - q).norm())
                .fold(0.0, f64::max);
            assert!(
                moved <= c.sweep_m(&a, &b, None) + 1e-12,
                "{moved} > {}",
                c.sweep_m(&a, &b, None)
            );
            let held = HeldObject {
                id: 1,
                // A long bar held near one end: it reaches further than the arm's own shapes.
                in_tcp: Isometry3::new(
                    nalgebra::Vector3::new(0.05, -0.02, 0.25),
                    nalgebra::Vector3::new(0.3, 0.0, 0.2),
                ),
                extent_m: [0.6, 0.05, 0.12],
            };
            let corners = |q: &[f64; DOF]| -> Vec<nalgebra::Vector3<f64>> {
                let box_in_base = chain.forward(q).tcp * held.in_tcp;
                (0..8)
                    .map(|k| {
                        let sign = |bit: usize| if k & (1 << bit) == 0 { -0.5 } else { 0.5 };
                        let e = held.extent_m;
                        box_in_base
                            * nalgebra::Point3::new(sign(0) * e[0], sign(1) * e[1], sign(2) * e[2])
                    })
                    .map(|p| p.coords)
                    .collect()
            };
            let carried = corners(&a)
                .iter()
                .zip(corners(&b))
                .map(|(p, q)| (p - q).norm())
                .fold(0.0, f64::max);
            let bound = c.sweep_m(&a, &b, Some(&held));
            assert!(carried <= bound + 1e-12, "held: {carried} > {bound}");
        }
        // The shoulder reaches the fingertips: about a metre.
        assert!((0.9..1.5).contains(&c.reach_m[0]), "{:?}", c.reach_m);
    }

    #[test]
    fn a_grasps_target_spares_the_fingers_only() {
        let c = checker();
        let tcp = PANDA
            .chain()
            .unwrap()
            .forward(&PANDA.ready_q_rad)
            .tcp
            .translation
            .vector;
        // An object between the open fingers, its top 9 mm under the hand: the fingers reach
        // it, the hand keeps clear of it unpadded.
        let between = Obstacle {
            id: 5,
            centre_in_base_m: [tcp.x, tcp.y, tcp.z + 0.014 - 0.03],
            extent_m: [0.04, 0.04, 0.06],
            yaw_rad: 0.0,
        };
        let as_target = |o: Obstacle| {
            let obstacles = [o];
            let around = Surroundings {
                obstacles: &obstacles,
                target: Some(5),
                ..Default::default()
            };
            c.check_in(&PANDA.ready_q_rad, &around)
        };
        assert_eq!(as_target(between), Ok(()));
        assert!(
            c.check(&PANDA.ready_q_rad, &[between]).is_err(),
            "any other object is padded"
        );
        // Pushed up into the palm: the hand body runs into it, target or not.
        let into_the_hand = Obstacle {
            centre_in_base_m: [tcp.x, tcp.y, tcp.z + 0.04],
            ..between
        };
        assert!(
            matches!(as_target(into_the_hand), Err(Contact::Object { ref link, object: 5 }) if !link.contains("finger")),
            "{:?}",
            as_target(into_the_hand)
        );
    }

    #[test]
    fn an_object_in_the_hand_is_checked_against_the_table_and_the_arm() {
        let chain = PANDA.chain().unwrap();
        let tcp_z = chain.forward(&PANDA.ready_q_rad).tcp.translation.vector.z;
        // A box 0.1 m tall held with its top 14 mm under the TCP (which points down: +z): its
        // bottom 86 mm under the TCP.
        let held = HeldObject {
            id: 9,
            in_tcp: Isometry3::translation(0.0, 0.0, 0.05 - 0.014),
            extent_m: [0.05, 0.05, 0.1],
        };
        let c = checker();
        let holding = |q: &[f64; DOF], obstacles: &[Obstacle]| {
            let around = Surroundings {
                obstacles,
                held: Some(&held),
                ..Default::default()
            };
            c.check_in(q, &around)
        };
        assert_eq!(
            holding(&PANDA.ready_q_rad, &[]),
            Ok(()),
            "{tcp_z} m up, it hangs clear"
        );
        // The TCP 8 cm over the table, pointing down: the hand clears it, the box does not.
        let mut low = chain.forward(&PANDA.ready_q_rad).tcp;
        low.translation.vector = nalgebra::Vector3::new(0.5, 0.0, 0.08);
        let q = chain
            .inverse(
                &low,
                &PANDA.ready_q_rad,
                &PANDA.ready_q_rad,
                &robot_model::IkConfig::default(),
            )
            .unwrap()
            .q;
        assert_eq!(c.check(&q, &[]), Ok(()), "the arm alone is clear");
        let hit = Contact::Held {
            held: 9,
            what: "the table".into(),
        };
        assert_eq!(holding(&q, &[]), Err(hit));
        // Another object under it, and the object itself where perception last saw it (not an
        // obstacle to itself: the planner leaves it out).
        let tcp = chain.forward(&PANDA.ready_q_rad).tcp.translation.vector;
        let under = Obstacle {
            id: 4,
            centre_in_base_m: [tcp.x, tcp.y, tcp.z - 0.14],
            extent_m: [0.1, 0.1, 0.1],
            yaw_rad: 0.0,
        };
        assert_eq!(
            holding(&PANDA.ready_q_rad, &[under]),
            Err(Contact::Held {
                held: 9,
                what: "object 4".into()
            })
        );
    }

    #[test]
    fn a_grasped_object_is_carried_and_checked_after_the_lift() {
        use crate::motion::{JointLimits, JointTrajectory};
        let chain = PANDA.chain().unwrap();
        let c = checker();
        let tcp = chain.forward(&PANDA.ready_q_rad).tcp;
        // A box 0.1 m tall between the fingers in the ready pose (the grasp closes there) ...
        let object = Obstacle {
            id: 9,
            centre_in_base_m: (tcp.translation.vector + nalgebra::Vector3::new(0.0, 0.0, -0.036))
                .into(),
            extent_m: [0.05, 0.05, 0.1],
            yaw_rad: 0.0,
        };
        // ... then carried down to 8 cm over the table, where the hand clears it and the box
        // does not.
        let mut low = tcp;
        low.translation.vector = nalgebra::Vector3::new(0.6, 0.0, 0.08);
        let q_low = chain
            .inverse(
                &low,
                &PANDA.ready_q_rad,
                &PANDA.ready_q_rad,
                &robot_model::IkConfig::default(),
            )
            .unwrap()
            .q;
        let limits = JointLimits::from_config(&Config::defaults().unwrap().robot, 1.0);
        let task = Task::new(vec![
            Segment::Gripper {
                q: PANDA.ready_q_rad,
                command: GripperMove::Grasp {
                    width_m: 0.05,
                    force_n: 20.0,
                },
                duration_s: 0.5,
            },
            Segment::Joint(JointTrajectory::plan(&PANDA.ready_q_rad, &q_low, &limits).unwrap()),
        ]);
        assert_eq!(c.check(&q_low, &[]), Ok(()), "the arm alone is clear");
        assert_eq!(
            c.check_task(&task, &[object], Some(9), None),
            Err((
                1,
                Contact::Held {
                    held: 9,
                    what: "the table".into()
                }
            ))
        );
        // Where it stood is no obstacle while the fingers hold it ...
        let before = Task::new(task.segments()[..1].to_vec());
        assert_eq!(c.check_task(&before, &[object], Some(9), None), Ok(()));
        // ... but after the lift the arm keeps clear of it there (a missed grasp left it): one
        // wider than the open fingers is in the way of the hand coming back.
        let wide = Obstacle {
            extent_m: [0.1, 0.1, 0.1],
            ..object
        };
        let mut back = task.segments()[..1].to_vec();
        back[0] = Segment::Gripper {
            q: q_low,
            command: GripperMove::Grasp {
                width_m: 0.05,
                force_n: 20.0,
            },
            duration_s: 0.5,
        };
        back.push(Segment::Joint(
            JointTrajectory::plan(&q_low, &PANDA.ready_q_rad, &limits).unwrap(),
        ));
        assert!(
            matches!(
                c.check_task(&Task::new(back), &[wide], Some(9), None),
                Err((1, Contact::Object { object: 9, .. }))
            ),
            "back into where it stood"
        );
    }

    #[test]
    fn every_link_must_stay_in_the_workspace_box_not_only_the_tcp() {
        let mut workspace = Config::defaults().unwrap().workspace;
        let chain = PANDA.chain().unwrap();
        let frames = chain.forward(&PANDA.ready_q_rad);
        // A box whose top is just above the TCP at the ready pose, under the elbow.
        workspace.box_max_m[2] = frames.tcp.translation.vector.z + 0.01;
        let c = CollisionChecker::new(&chain, PANDA.urdf, &workspace).unwrap();
        assert!(
            matches!(
                c.check(&PANDA.ready_q_rad, &[]),
                Err(Contact::LinkOutside { .. })
            ),
            "{:?}",
            c.check(&PANDA.ready_q_rad, &[])
        );
    }
}
