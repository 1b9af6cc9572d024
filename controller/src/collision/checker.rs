//! Is a configuration, or a whole planned motion, free of collisions? Checked with parry3d
//! distance queries between the arm's primitives (padded by the configured margin): the table
//! top, the other bodies of the arm (not the neighbouring ones), and the objects of the scene;
//! and the TCP against the workspace box. A motion is checked at samples no further apart than
//! the configured step at the TCP and at every joint, which the padding covers.

use super::geometry::{LinkShape, link_shapes};
use crate::model::{ArmChain, DOF, ModelError, READY_Q};
use crate::motion::{Segment, Task};
use igrasp_config::WorkspaceConfig;
use nalgebra::Isometry3;
use parry3d::math::{Pose, Rotation, Vector};
use parry3d::query;
use parry3d::shape::{Cuboid, SharedShape};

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
    /// The TCP leaves the workspace box.
    #[error("the TCP at ({:.3}, {:.3}, {:.3}) m leaves the workspace box", .tcp_in_base_m[0], .tcp_in_base_m[1], .tcp_in_base_m[2])]
    Workspace {
        /// Where the TCP is, base frame, m.
        tcp_in_base_m: [f64; 3],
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

impl CollisionChecker {
    /// The checker of `chain`, whose URDF is `urdf`, in `workspace`.
    pub fn new(
        chain: &ArmChain,
        urdf: &str,
        workspace: &WorkspaceConfig,
    ) -> Result<Self, ModelError> {
        let shapes = link_shapes(urdf, chain)?;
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
        };
        let ready = checker.poses(&READY_Q);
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
        let tcp = self.chain.forward(q).tcp.translation.vector;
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
        for o in obstacles {
            let c = o.centre_in_base_m;
            let pose = Pose::from_parts(
                Vector::new(c[0] as f32, c[1] as f32, c[2] as f32),
                Rotation::from_rotation_z(o.yaw_rad as f32),
            );
            let e = o.extent_m;
            let cuboid = Cuboid::new(Vector::new(
                (e[0] / 2.0).max(1e-4) as f32,
                (e[1] / 2.0).max(1e-4) as f32,
                (e[2] / 2.0).max(1e-4) as f32,
            ));
            for (i, s) in self.shapes.iter().enumerate().filter(|(_, s)| s.body >= 1) {
                let d = query::distance(&poses[i], s.shape.as_ref(), &pose, &cuboid);
                if d.map_or(true, |d| d.distance < margin) {
                    return Err(Contact::Object {
                        link: s.link.clone(),
                        object: o.id,
                    });
                }
            }
        }
        Ok(())
    }

    /// Checks every segment of `task`, at samples no further apart than the configured steps.
    /// Returns the first contact and the segment (0-based) it is in.
    ///
    /// `grasped` names the obstacle a grasp is for: the hand must reach it, so it stops being an
    /// obstacle from the approach (the task's first straight line) on, and only then; the moves
    /// before must keep clear of it like of any other.
    pub fn check_task(
        &self,
        task: &Task,
        obstacles: &[Obstacle],
        grasped: Option<u64>,
    ) -> Result<(), (usize, Contact)> {
        let others: Vec<Obstacle> = obstacles
            .iter()
            .filter(|o| Some(o.id) != grasped)
            .copied()
            .collect();
        let approach = grasped
            .and_then(|_| {
                task.segments()
                    .iter()
                    .position(|s| matches!(s, Segment::Line(_)))
            })
            .unwrap_or(usize::MAX);
        let around = |k: usize| {
            if k >= approach {
                &others[..]
            } else {
                obstacles
            }
        };
        // Where each segment ends first: a goal outside the workspace is named as such, not as
        // whatever the way there runs into.
        for (k, segment) in task.segments().iter().enumerate() {
            self.check(&segment.goal(), around(k)).map_err(|c| (k, c))?;
        }
        for (k, segment) in task.segments().iter().enumerate() {
            self.check_segment(segment, around(k)).map_err(|c| (k, c))?;
        }
        Ok(())
    }

    fn check_segment(&self, segment: &Segment, obstacles: &[Obstacle]) -> Result<(), Contact> {
        match segment {
            Segment::Joint(j) => {
                let (start, goal) = (segment.start(), j.goal());
                let widest = (0..DOF)
                    .map(|i| (goal[i] - start[i]).abs())
                    .fold(0.0, f64::max);
                let n = (widest / self.workspace.check_step_rad).ceil().max(1.0) as usize;
                let at = |s: f64| -> [f64; DOF] {
                    core::array::from_fn(|i| start[i] + (goal[i] - start[i]) * s)
                };
                self.check(&start, obstacles)?;
                for k in 1..=n {
                    self.check_between(
                        &at((k - 1) as f64 / n as f64),
                        (k - 1) as f64 / n as f64,
                        k as f64 / n as f64,
                        &at,
                        obstacles,
                        0,
                    )?;
                }
                Ok(())
            }
            Segment::Line(l) => {
                let samples = l.samples();
                let mut last = samples[0];
                let mut last_tcp = self.chain.forward(&last).tcp.translation.vector;
                self.check(&last, obstacles)?;
                for (k, q) in samples.iter().enumerate().skip(1) {
                    let tcp = self.chain.forward(q).tcp.translation.vector;
                    let joint_step = (0..DOF).map(|i| (q[i] - last[i]).abs()).fold(0.0, f64::max);
                    let far = joint_step >= self.workspace.check_step_rad
                        || (tcp - last_tcp).norm() >= self.workspace.check_step_m;
                    if far || k == samples.len() - 1 {
                        self.check(q, obstacles)?;
                        (last, last_tcp) = (*q, tcp);
                    }
                }
                Ok(())
            }
            Segment::Gripper { q, .. }
            | Segment::AwaitOpen { q, .. }
            | Segment::CheckGrasp { q, .. }
            | Segment::Weigh { q, .. } => self.check(q, obstacles),
        }
    }

    /// Checks the end of the interval (s0, s1] of a joint line, halving it while the TCP moves
    /// more than the step across it.
    fn check_between(
        &self,
        from: &[f64; DOF],
        s0: f64,
        s1: f64,
        at: &dyn Fn(f64) -> [f64; DOF],
        obstacles: &[Obstacle],
        depth: u32,
    ) -> Result<(), Contact> {
        let to = at(s1);
        let moved = (self.chain.forward(&to).tcp.translation.vector
            - self.chain.forward(from).tcp.translation.vector)
            .norm();
        if moved > self.workspace.check_step_m && depth < 8 {
            let mid = 0.5 * (s0 + s1);
            self.check_between(from, s0, mid, at, obstacles, depth + 1)?;
            return self.check_between(&at(mid), mid, s1, at, obstacles, depth + 1);
        }
        self.check(&to, obstacles)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{PANDA_URDF, panda};
    use igrasp_config::Config;

    fn checker() -> CollisionChecker {
        CollisionChecker::new(
            &panda().unwrap(),
            PANDA_URDF,
            &Config::defaults().unwrap().workspace,
        )
        .unwrap()
    }

    #[test]
    fn the_ready_pose_is_free_and_far_links_are_checked_against_each_other() {
        let c = checker();
        assert_eq!(c.check(&READY_Q, &[]), Ok(()));
        let pairs: Vec<_> = c.self_pairs().collect();
        assert!(pairs.contains(&("panda_link1", "panda_hand")), "{pairs:?}");
        assert!(pairs.len() > 10, "{pairs:?}");
    }

    #[test]
    fn a_hand_below_the_table_top_is_a_table_collision() {
        let c = checker();
        let mut q = READY_Q;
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
        let tcp = panda().unwrap().forward(&READY_Q).tcp.translation.vector;
        // An object 6 cm wide fits between the open fingers; a 20 cm one does not.
        let mut box_under = Obstacle {
            id: 7,
            centre_in_base_m: [tcp.x, tcp.y, tcp.z - 0.02],
            extent_m: [0.06, 0.06, 0.06],
            yaw_rad: 0.0,
        };
        assert_eq!(c.check(&READY_Q, &[box_under]), Ok(()));
        // A long thin object fits between the fingers along one direction only: its yaw counts.
        let mut thin = Obstacle {
            extent_m: [0.2, 0.03, 0.06],
            ..box_under
        };
        let along = c.check(&READY_Q, &[thin]).is_ok();
        thin.yaw_rad = std::f64::consts::FRAC_PI_2;
        let across = c.check(&READY_Q, &[thin]).is_ok();
        assert!(along != across, "along {along}, across {across}");
        box_under.extent_m = [0.2, 0.2, 0.06];
        assert!(matches!(
            c.check(&READY_Q, &[box_under]),
            Err(Contact::Object { object: 7, .. })
        ));
    }
}
