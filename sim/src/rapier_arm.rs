//! The Panda as rapier3d simulates it: the fake arm's default engine, and so an independent
//! check of the controller's own dynamics model. The arm is the URDF loaded by rapier3d-urdf as
//! a reduced-coordinates multibody with its base fixed, stepped at 1 ms.
//!
//! - Gravity does not act on the arm's links: the real robot compensates it inside, so commanded
//!   torques exclude it. (Objects, when there are some, keep their weight.)
//! - A joint torque is applied as equal and opposite torques about the joint's world axis on
//!   its child and parent links: exactly the generalized force on that joint, nothing on the
//!   others.
//! - The fingers are force-limited velocity servos, like the Franka Hand: they move to a width,
//!   or close at a speed until the object between them pushes back with the grasp force.
//!
//! - Joint friction is the identified model of REFERENCE.md, applied against the motion.
//!
//! The table and the scene's objects share the world ([`crate::rapier_scene`]). rapier is f32:
//! states and torques cross this boundary as f64.

use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};
use robot_model::PANDA;
use shm_types::N_JOINTS;

/// Why the arm could not be built.
#[derive(Debug, thiserror::Error)]
pub enum RapierArmError {
    /// rapier3d-urdf refused the URDF.
    #[error("URDF: {0}")]
    Urdf(String),
    /// A joint the arm needs is missing or is not what it should be.
    #[error("URDF: {0}")]
    Joint(String),
}

/// Step of the engine, s: the robot's control period.
pub const STEP_S: f32 = 0.001;

/// Contact iterations per substep: a squeeze between two servoed fingers needs more than one.
const PGS_ITERATIONS: usize = 8;

/// Natural frequency of contact constraints, Hz (rapier's default is 30).
const CONTACT_HZ: f32 = 300.0;

/// Reflected inertia of each finger's drive, kg: the Hand's fingers are geared, not 15 g free.
const FINGER_ARMATURE_KG: f32 = 0.5;

/// Holding torque of a braked joint, Nm: far beyond anything the arm or a grasped object puts
/// on it.
const BRAKE_TORQUE_NM: f32 = 1e4;

/// Friction coefficient of the arm's surfaces (the finger pads are rubber-like).
const FINGER_FRICTION: f32 = 1.0;

/// One arm joint in the multibody.
#[derive(Debug, Clone, Copy)]
struct ArmJoint {
    /// The child link's id in the multibody.
    link: usize,
    child: RigidBodyHandle,
    parent: RigidBodyHandle,
}

/// Collision groups: the base links never touch the table they stand on.
pub(crate) const BASE: Group = Group::GROUP_1;
pub(crate) const ARM: Group = Group::GROUP_2;
pub(crate) const TABLE: Group = Group::GROUP_3;
pub(crate) const OBJECT: Group = Group::GROUP_4;

/// What a collider is, in its `user_data`: contacts are told apart by it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Part {
    /// The base links, the table, anything else.
    Other = 0,
    /// A moving arm link or the hand.
    Link = 1,
    /// A finger.
    Finger = 2,
    /// The table.
    Table = 3,
    /// A scene object.
    Object = 4,
}

impl Part {
    pub(crate) fn of(collider: &Collider) -> Part {
        match collider.user_data {
            1 => Part::Link,
            2 => Part::Finger,
            3 => Part::Table,
            4 => Part::Object,
            _ => Part::Other,
        }
    }
}

/// Links whose collision shapes reach the table top they stand on.
const BASE_LINKS: [&str; 2] = ["panda_link0", "panda_link1"];

/// The arm in its rapier world.
pub struct RapierArm {
    pub(crate) world: PhysicsWorld,
    /// The table's collider, when there is one.
    pub(crate) table: Option<ColliderHandle>,
    /// The scene's objects: ground-truth id and body.
    pub(crate) objects: Vec<(u32, RigidBodyHandle)>,
    /// Any joint of the multibody (its child's handle) finds the multibody.
    handle: MultibodyJointHandle,
    joints: [ArmJoint; N_JOINTS],
    /// Multibody link ids of the two fingers.
    fingers: Vec<usize>,
    /// The URDF link name of each arm collider, for reports.
    pub(crate) collider_links: Vec<(ColliderHandle, String)>,
}

impl RapierArm {
    /// The arm of `urdf` (text) at `q0`, at rest; joints named `panda_joint1` to `panda_joint7`.
    pub fn new(urdf: &str, q0: &[f64; N_JOINTS]) -> Result<Self, RapierArmError> {
        let options = UrdfLoaderOptions {
            make_roots_fixed: true,
            rigid_body_blueprint: RigidBodyBuilder::dynamic()
                .gravity_scale(0.0)
                .can_sleep(false),
            ..Default::default()
        };
        let (robot, model) = UrdfRobot::from_str(urdf, options, std::path::Path::new("."))
            .map_err(|e| RapierArmError::Urdf(e.to_string()))?;
        let names: Vec<String> = robot
            .joints
            .iter()
            .map(|j| model.joints[j.urdf_joint_index].name.clone())
            .collect();
        let link_names: Vec<String> = robot
            .links
            .iter()
            .map(|l| model.links[l.urdf_link_index].name.clone())
            .collect();
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, 0.0, -9.81);
        world.integration_parameters.dt = STEP_S;
        world.integration_parameters.contact_recycling = false;
        world.integration_parameters.num_internal_pgs_iterations = PGS_ITERATIONS;
        // Stiff contacts: a 40 N squeeze must not sink the fingers millimetres into an object.
        world
            .integration_parameters
            .contact_softness
            .natural_frequency = CONTACT_HZ;
        let handles = robot.insert_using_multibody_joints(
            &mut world.bodies,
            &mut world.colliders,
            &mut world.multibody_joints,
            UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
        );
        let mut collider_links = Vec::new();
        for (link, name) in handles.links.iter().zip(&link_names) {
            let (groups, part) = if BASE_LINKS.contains(&name.as_str()) {
                let g = InteractionGroups::new(BASE, OBJECT, InteractionTestMode::And);
                (g, Part::Other)
            } else {
                let g = InteractionGroups::new(ARM, TABLE | OBJECT, InteractionTestMode::And);
                let finger = name.contains("finger");
                (g, if finger { Part::Finger } else { Part::Link })
            };
            for c in &link.colliders {
                if let Some(collider) = world.colliders.get_mut(c.handle) {
                    collider.set_collision_groups(groups);
                    collider.user_data = part as u128;
                    collider.set_friction(FINGER_FRICTION);
                    collider_links.push((c.handle, name.clone()));
                }
            }
        }
        let find = |name: &str| {
            names
                .iter()
                .position(|n| n == name)
                .and_then(|k| Some((handles.joints[k].joint?, &handles.joints[k])))
                .ok_or_else(|| RapierArmError::Joint(format!("no movable joint {name:?}")))
        };
        let mut joints = Vec::with_capacity(N_JOINTS);
        let mut handle = None;
        for j in 1..=N_JOINTS {
            let (h, ends) = find(&format!("panda_joint{j}"))?;
            let (_, link) = world.multibody_joints.get(h).ok_or_else(|| {
                RapierArmError::Joint(format!("panda_joint{j} is not in a multibody"))
            })?;
            joints.push(ArmJoint {
                link,
                child: ends.link2,
                parent: ends.link1,
            });
            handle = Some(h);
        }
        let fingers: Vec<usize> = ["panda_finger_joint1", "panda_finger_joint2"]
            .iter()
            .filter_map(|n| find(n).ok())
            .filter_map(|(h, _)| world.multibody_joints.get(h).map(|(_, link)| link))
            .collect();
        let handle = handle.ok_or_else(|| RapierArmError::Joint("no arm joints".into()))?;
        let joints: [ArmJoint; N_JOINTS] = joints
            .try_into()
            .map_err(|_| RapierArmError::Joint("not 7 arm joints".into()))?;
        let mut arm = Self {
            world,
            table: None,
            objects: Vec::new(),
            collider_links,
            handle,
            joints,
            fingers,
        };
        arm.set_pose(q0);
        Ok(arm)
    }

    /// Puts the arm at `q` (rad) at rest, fingers open and held.
    fn set_pose(&mut self, q: &[f64; N_JOINTS]) {
        let Some((mb, _)) = self.world.multibody_joints.get_mut(self.handle) else {
            return;
        };
        // The first kinematics pass folds the fixed root away; only then are the generalized
        // indices final.
        mb.forward_kinematics(&self.world.bodies, true);
        mb.damping_mut().fill(0.0);
        let mut displacement = vec![0.0; mb.ndofs()];
        for (j, joint) in self.joints.iter().enumerate() {
            if let Some(link) = mb.link(joint.link) {
                displacement[link.assembly_id()] = q[j] as f32 - link.joint.coords()[3];
            }
        }
        for &f in &self.fingers {
            if let Some(link) = mb.link(f) {
                displacement[link.assembly_id()] =
                    (PANDA.hand.max_width_m / 2.0) as f32 - link.joint.coords()[0];
            }
        }
        mb.apply_displacements(&displacement);
        mb.forward_kinematics(&self.world.bodies, false);
        mb.update_rigid_bodies(&mut self.world.bodies, true);
        mb.generalized_velocity_mut().fill(0.0);
        for &f in &self.fingers {
            let dof = mb.link(f).map(|l| l.assembly_id());
            if let Some(dof) = dof {
                mb.armature_mut()[dof] = FINGER_ARMATURE_KG;
            }
            if let Some(link) = mb.link_mut(f) {
                link.joint
                    .data
                    .set_motor_velocity(JointAxis::LinX, 0.0, 0.0)
                    .set_motor_max_force(JointAxis::LinX, 1e4);
            }
        }
    }

    /// Drives the fingers: each moves at most `speed_m_per_s / 2` towards half of `width_m`
    /// with at most `force_n` (a grasp: `width_m` 0, the fingers stop on what is between them).
    pub fn command_fingers(&mut self, width_m: f64, speed_m_per_s: f64, force_n: f64) {
        let Some((mb, _)) = self.world.multibody_joints.get_mut(self.handle) else {
            return;
        };
        for &f in &self.fingers {
            if let Some(link) = mb.link_mut(f) {
                let q = f64::from(link.joint.coords()[0]);
                let v = ((width_m / 2.0 - q) / f64::from(STEP_S))
                    .clamp(-speed_m_per_s / 2.0, speed_m_per_s / 2.0);
                link.joint
                    .data
                    .set_motor_velocity(JointAxis::LinX, v as f32, 0.0)
                    .set_motor_max_force(JointAxis::LinX, force_n as f32);
            }
        }
    }

    /// Distance between the fingers, m, within the hand's range (the engine's limits let a
    /// squeezed finger pass its stop by a hair).
    pub fn finger_width_m(&self) -> f64 {
        let Some((mb, _)) = self.world.multibody_joints.get(self.handle) else {
            return 0.0;
        };
        self.fingers
            .iter()
            .filter_map(|&f| mb.link(f))
            .map(|l| f64::from(l.joint.coords()[0]))
            .sum::<f64>()
            .clamp(0.0, PANDA.hand.max_width_m)
    }

    /// Joint positions, rad.
    pub fn q(&self) -> [f64; N_JOINTS] {
        let mut q = [0.0; N_JOINTS];
        if let Some((mb, _)) = self.world.multibody_joints.get(self.handle) {
            for (j, joint) in self.joints.iter().enumerate() {
                if let Some(link) = mb.link(joint.link) {
                    q[j] = f64::from(link.joint.coords()[3]);
                }
            }
        }
        q
    }

    /// Joint velocities, rad/s.
    pub fn dq(&self) -> [f64; N_JOINTS] {
        let mut dq = [0.0; N_JOINTS];
        if let Some((mb, _)) = self.world.multibody_joints.get(self.handle) {
            for (j, joint) in self.joints.iter().enumerate() {
                if let Some(link) = mb.link(joint.link) {
                    dq[j] = f64::from(mb.joint_velocity(link)[0]);
                }
            }
        }
        dq
    }

    /// Applies `tau` (Nm, gravity excluded) less the joints' friction at the current velocity
    /// for one step of [`STEP_S`].
    pub fn step(&mut self, tau: &[f64; N_JOINTS]) {
        self.set_brakes(false);
        let f = robot_model::friction::torques(&self.dq());
        let tau: [f64; N_JOINTS] = core::array::from_fn(|i| tau[i] - f[i]);
        self.apply_and_step(&tau);
    }

    /// One step with the arm's brakes on: its joints stay where they are; the fingers and the
    /// world go on.
    pub fn step_braked(&mut self) {
        self.set_brakes(true);
        self.halt();
        self.apply_and_step(&[0.0; N_JOINTS]);
        self.halt();
    }

    /// Brakes as joint motors holding zero velocity with [`BRAKE_TORQUE_NM`] (a held object's
    /// weight or a push must not make a braked arm creep), or released.
    fn set_brakes(&mut self, on: bool) {
        let Some((mb, _)) = self.world.multibody_joints.get_mut(self.handle) else {
            return;
        };
        let force = if on { BRAKE_TORQUE_NM } else { 0.0 };
        for joint in &self.joints {
            if let Some(link) = mb.link_mut(joint.link) {
                link.joint
                    .data
                    .set_motor_velocity(JointAxis::AngX, 0.0, 0.0)
                    .set_motor_max_force(JointAxis::AngX, force);
            }
        }
    }

    /// Stops the arm's joints where they are (their velocities zeroed), without stepping.
    pub fn halt(&mut self) {
        let Some((mb, _)) = self.world.multibody_joints.get_mut(self.handle) else {
            return;
        };
        let dofs: [Option<usize>; N_JOINTS] =
            core::array::from_fn(|j| mb.link(self.joints[j].link).map(|l| l.assembly_id()));
        for dof in dofs.into_iter().flatten() {
            mb.generalized_velocity_mut()[dof] = 0.0;
        }
    }

    fn apply_and_step(&mut self, tau: &[f64; N_JOINTS]) {
        let Some((mb, _)) = self.world.multibody_joints.get(self.handle) else {
            return;
        };
        let mut axes = [Vector::ZERO; N_JOINTS];
        for (j, joint) in self.joints.iter().enumerate() {
            if let Some(link) = mb.link(joint.link) {
                let frame = link.joint().data.local_frame2.rotation;
                axes[j] = link.local_to_world().rotation * (frame * Vector::X);
            }
        }
        for joint in &self.joints {
            for h in [joint.child, joint.parent] {
                if let Some(body) = self.world.bodies.get_mut(h) {
                    body.reset_torques(false);
                    body.reset_forces(false);
                }
            }
        }
        for (j, joint) in self.joints.iter().enumerate() {
            let t = axes[j] * tau[j] as f32;
            if let Some(child) = self.world.bodies.get_mut(joint.child) {
                child.add_torque(t, true);
            }
            if let Some(parent) = self.world.bodies.get_mut(joint.parent) {
                parent.add_torque(-t, true);
            }
        }
        self.world.step();
    }
}
