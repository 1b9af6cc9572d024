//! The world around the rapier arm: the table, the scene's objects as rigid bodies with their
//! weight and friction, and the contact forces the robot's reflexes watch.

use crate::rapier_arm::{ARM, OBJECT, Part, RapierArm, TABLE};
use crate::scene::Scene;
use crate::solid::object_solids;
use rapier3d::prelude::*;

/// Thickness of the table slab, m.
const TABLE_THICKNESS_M: f32 = 0.04;
/// How far below the table top the floor is, m: what falls off the table lands there.
const FLOOR_BELOW_TABLE_M: f32 = 0.75;

/// Density of the scene's objects, kg/m^3: household objects are mostly air and card; this
/// gives a coke can 0.17 kg, a sugar box 0.28 kg and a 7 cm apple 0.07 kg.
pub const OBJECT_DENSITY_KG_PER_M3: f32 = 400.0;

/// Angular damping of the objects, 1/s: rapier has no rolling resistance, and without it a
/// ball or a lying capsule creeps away on a level table.
const ROLLING_DAMPING: f32 = 5.0;

/// Friction coefficient of the objects and of the table.
const OBJECT_FRICTION: f32 = 0.8;
const TABLE_FRICTION: f32 = 0.5;

/// The forces in contact during the last step, N.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactForces {
    /// Between the arm (links, hand or fingers) and the table, plus between the links or hand
    /// and any object: what the robot's collision reflex sees (with [`Self::fingers_net_n`]
    /// while the hand is not closing on something).
    pub collision_n: f64,
    /// Between the fingers and objects, every contact's size added: how hard a grasp squeezes.
    pub grasp_n: f64,
    /// The objects' net push on the fingers (vector sum): a held object's weight, or fingers
    /// pushed onto or with an object.
    pub fingers_net_n: f64,
    /// Between the arm and the table alone.
    pub table_n: f64,
}

/// Where an object is: its body frame (the footprint centre at the table, turned by its yaw,
/// when it stands where the scene put it), base frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectPose {
    /// Ground-truth id.
    pub id: u32,
    /// Position of the body frame, base frame, m.
    pub position_m: [f64; 3],
    /// Orientation of the body frame in the base frame, unit quaternion (x, y, z, w).
    pub orientation_xyzw: [f64; 4],
}

impl RapierArm {
    /// Adds a table: a slab whose top is at `top_z_m` over the rectangle from `min_m` to `max_m`
    /// (x, y), base frame, m.
    pub fn with_table(mut self, top_z_m: f64, min_m: [f64; 2], max_m: [f64; 2]) -> Self {
        let half = |k: usize| ((max_m[k] - min_m[k]) / 2.0).abs().max(1e-3) as f32;
        let mid = |k: usize| ((max_m[k] + min_m[k]) / 2.0) as f32;
        let surface = |c: ColliderBuilder| {
            c.friction(TABLE_FRICTION)
                .user_data(Part::Table as u128)
                .collision_groups(InteractionGroups::new(
                    TABLE,
                    ARM | OBJECT,
                    InteractionTestMode::And,
                ))
        };
        let slab = ColliderBuilder::cuboid(half(0), half(1), TABLE_THICKNESS_M / 2.0).translation(
            Vector::new(mid(0), mid(1), top_z_m as f32 - TABLE_THICKNESS_M / 2.0),
        );
        self.table = Some(self.world.colliders.insert(surface(slab)));
        let floor_z = top_z_m as f32 - FLOOR_BELOW_TABLE_M - 0.05;
        let floor =
            ColliderBuilder::cuboid(5.0, 5.0, 0.05).translation(Vector::new(0.0, 0.0, floor_z));
        self.world.colliders.insert(surface(floor));
        self
    }

    /// Adds `scene`'s table and its objects, each a rigid body of its catalog parts with
    /// [`OBJECT_DENSITY_KG_PER_M3`], standing where the scene puts it.
    pub fn with_scene(self, scene: &Scene) -> Self {
        let t = &scene.table;
        let mut arm = self.with_table(
            f64::from(t.top_z_m),
            [f64::from(t.min_m[0]), f64::from(t.min_m[1])],
            [f64::from(t.max_m[0]), f64::from(t.max_m[1])],
        );
        for object in &scene.objects {
            let frame = object.frame();
            let parts: Vec<(Pose, SharedShape)> = object_solids(object)
                .into_iter()
                .map(|s| (frame.inverse() * s.pose_in_base, s.shape))
                .collect();
            let body = RigidBodyBuilder::dynamic()
                .pose(frame)
                .angular_damping(ROLLING_DAMPING)
                .build();
            let collider = ColliderBuilder::compound(parts).density(OBJECT_DENSITY_KG_PER_M3);
            let h = arm.insert_object(body, collider);
            arm.objects.push((object.id, h));
        }
        arm
    }

    /// Adds a box (`size_m` along x, y, z, base frame, centre `centre_m`) of `mass_kg` that the
    /// fingers can close on; `weightless` keeps it where it is without support (a test fixture).
    pub fn add_box(
        &mut self,
        centre_m: [f64; 3],
        size_m: [f64; 3],
        mass_kg: f64,
        weightless: bool,
    ) -> RigidBodyHandle {
        let body = RigidBodyBuilder::dynamic()
            .translation(Vector::new(
                centre_m[0] as f32,
                centre_m[1] as f32,
                centre_m[2] as f32,
            ))
            .gravity_scale(if weightless { 0.0 } else { 1.0 })
            .can_sleep(false)
            .build();
        let half = size_m.map(|s| (s / 2.0) as f32);
        let volume = size_m.iter().product::<f64>().max(1e-9);
        let collider =
            ColliderBuilder::cuboid(half[0], half[1], half[2]).density((mass_kg / volume) as f32);
        self.insert_object(body, collider)
    }

    /// Inserts `body` with `collider` as an object: its friction, its tag, its contacts.
    fn insert_object(&mut self, body: RigidBody, collider: ColliderBuilder) -> RigidBodyHandle {
        let h = self.world.bodies.insert(body);
        let collider = collider
            .friction(OBJECT_FRICTION)
            .user_data(Part::Object as u128)
            .collision_groups(InteractionGroups::new(
                OBJECT,
                Group::ALL,
                InteractionTestMode::And,
            ));
        self.world
            .colliders
            .insert_with_parent(collider, h, &mut self.world.bodies);
        h
    }

    /// Centre of a body, base frame, m.
    pub fn body_position_m(&self, h: RigidBodyHandle) -> Option<[f64; 3]> {
        self.world.bodies.get(h).map(|b| {
            let t = b.translation();
            [f64::from(t.x), f64::from(t.y), f64::from(t.z)]
        })
    }

    /// Mass of a body, kg.
    pub fn body_mass_kg(&self, h: RigidBodyHandle) -> Option<f64> {
        self.world.bodies.get(h).map(|b| f64::from(b.mass()))
    }

    /// The scene objects' masses, in the scene's order: ground-truth id and kg.
    pub fn object_masses_kg(&self) -> impl Iterator<Item = (u32, f64)> + '_ {
        self.objects
            .iter()
            .filter_map(|&(id, h)| Some((id, self.body_mass_kg(h)?)))
    }

    /// The scene objects' current poses, in the scene's order.
    pub fn object_poses(&self) -> impl Iterator<Item = ObjectPose> + '_ {
        self.objects.iter().filter_map(|&(id, h)| {
            let b = self.world.bodies.get(h)?;
            let p = b.position();
            let (t, r) = (p.translation, p.rotation);
            Some(ObjectPose {
                id,
                position_m: [t.x, t.y, t.z].map(f64::from),
                orientation_xyzw: [r.x, r.y, r.z, r.w].map(f64::from),
            })
        })
    }

    /// The contact forces of the last step, from the contact impulses over the step.
    pub fn contact_forces(&self) -> ContactForces {
        let dt = self.world.integration_parameters.dt;
        let mut forces = ContactForces::default();
        // The objects' push on the fingers, summed as vectors: a squeeze cancels, fingertips
        // landing on an object or a held object pressed into the table do not.
        let mut on_fingers = Vector::ZERO;
        for pair in self.world.narrow_phase.contact_pairs() {
            let (Some(a), Some(b)) = (
                self.world.colliders.get(pair.collider1),
                self.world.colliders.get(pair.collider2),
            ) else {
                continue;
            };
            let f = f64::from(pair.total_impulse_magnitude() / dt);
            if f == 0.0 {
                continue;
            }
            let (pa, pb) = (Part::of(a), Part::of(b));
            let arm = |p: Part| matches!(p, Part::Link | Part::Finger);
            let has = |p: Part| pa == p || pb == p;
            if has(Part::Table) && (arm(pa) || arm(pb)) {
                forces.table_n += f;
                forces.collision_n += f;
            } else if has(Part::Object) && has(Part::Link) {
                forces.collision_n += f;
            } else if has(Part::Object) && has(Part::Finger) {
                forces.grasp_n += f;
                // The contact impulse pushes collider 2 along the normal, collider 1 against it.
                let sign = if pa == Part::Finger { -1.0 } else { 1.0 };
                for m in pair.manifolds() {
                    let impulse: f32 = m.points.iter().map(|p| p.data.impulse).sum();
                    on_fingers += m.data.normal * (sign * impulse / dt);
                }
            }
        }
        forces.fingers_net_n = f64::from(on_fingers.length());
        forces
    }

    /// The contacts of the last step that pushed with more than 1 N, strongest first, as
    /// "panda_hand on object 8: 35.2 N; ..." (for the log of a collision reflex).
    pub fn describe_contacts(&self) -> String {
        let dt = self.world.integration_parameters.dt;
        let name = |h: ColliderHandle, c: &Collider| match Part::of(c) {
            Part::Table => "table".to_string(),
            Part::Object => {
                let id = c
                    .parent()
                    .and_then(|b| self.objects.iter().find(|o| o.1 == b));
                id.map_or("an object".into(), |o| format!("object {}", o.0))
            }
            _ => self
                .collider_links
                .iter()
                .find(|l| l.0 == h)
                .map_or("the arm".into(), |l| l.1.clone()),
        };
        let mut pairs: Vec<(f64, String)> = self
            .world
            .narrow_phase
            .contact_pairs()
            .filter_map(|pair| {
                let a = self.world.colliders.get(pair.collider1)?;
                let b = self.world.colliders.get(pair.collider2)?;
                let f = f64::from(pair.total_impulse_magnitude() / dt);
                (f > 1.0).then(|| {
                    (
                        f,
                        format!("{} on {}", name(pair.collider1, a), name(pair.collider2, b)),
                    )
                })
            })
            .collect();
        pairs.sort_by(|a, b| b.0.total_cmp(&a.0));
        let parts: Vec<String> = pairs
            .iter()
            .map(|(f, s)| format!("{s}: {f:.1} N"))
            .collect();
        parts.join("; ")
    }

    /// Force between the arm and the table during the last step, N (0 without a table).
    pub fn table_contact_force_n(&self) -> f64 {
        self.contact_forces().table_n
    }
}
