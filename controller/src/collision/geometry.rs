//! The arm's collision shapes from the URDF's `<collision>` primitives (box, cylinder, sphere),
//! each attached to the chain body that carries it: body 0 is the fixed base, body i (1..=7)
//! moves with joint i. Fixed joints are folded in; movable joints off the chain (the fingers)
//! are taken fully open, so the envelope covers every opening.

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use parry3d::shape::{Ball, Cuboid, Cylinder, SharedShape};
use robot_model::{ArmChain, DOF, ModelError, urdf_pose as pose};
use std::collections::HashMap;

/// One collision primitive.
#[derive(Clone)]
pub struct LinkShape {
    /// The URDF link it belongs to.
    pub link: String,
    /// 0: the base; i in 1..=7: the body moved by joint i.
    pub body: usize,
    /// Pose of the shape's own frame in the body frame (parry's shape axes: a cylinder along y).
    pub in_body: Isometry3<f64>,
    /// The shape, m.
    pub shape: SharedShape,
    /// The link moves on a prismatic joint off the chain: a finger.
    pub finger: bool,
}

impl core::fmt::Debug for LinkShape {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("LinkShape")
            .field("link", &self.link)
            .field("body", &self.body)
            .finish_non_exhaustive()
    }
}

/// The shapes of every link of `text` (a URDF) for `chain`, which was loaded from it.
pub fn link_shapes(text: &str, chain: &ArmChain) -> Result<Vec<LinkShape>, ModelError> {
    let robot = urdf_rs::read_from_string(text).map_err(|e| ModelError::Parse(e.to_string()))?;
    let body_of_joint: HashMap<&str, usize> = chain
        .joints
        .iter()
        .enumerate()
        .map(|(i, j)| (j.name.as_str(), i + 1))
        .collect();
    let child_links: HashMap<&str, ()> = robot
        .joints
        .iter()
        .map(|j| (j.child.link.as_str(), ()))
        .collect();
    let root = robot
        .links
        .iter()
        .find(|l| !child_links.contains_key(l.name.as_str()))
        .map(|l| l.name.as_str())
        .ok_or(ModelError::Roots {
            count: 0,
            names: String::new(),
        })?;
    let mut children: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
    for j in &robot.joints {
        children.entry(j.parent.link.as_str()).or_default().push(j);
    }
    let links: HashMap<&str, &urdf_rs::Link> =
        robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
    let mut shapes = Vec::new();
    let mut stack = vec![(root, 0usize, Isometry3::identity(), false)];
    while let Some((name, body, in_body, finger)) = stack.pop() {
        if let Some(link) = links.get(name) {
            for c in &link.collision {
                let local = in_body * pose(&c.origin);
                let (shape, axis_fix) = primitive(name, &c.geometry)?;
                shapes.push(LinkShape {
                    link: name.to_owned(),
                    body,
                    in_body: local * axis_fix,
                    shape,
                    finger,
                });
            }
        }
        for j in children.get(name).into_iter().flatten() {
            let child = j.child.link.as_str();
            match body_of_joint.get(j.name.as_str()) {
                Some(&b) => stack.push((child, b, Isometry3::identity(), false)),
                None => {
                    // Fixed, or movable but off the chain (a finger): fully open.
                    let prismatic = j.joint_type == urdf_rs::JointType::Prismatic;
                    let open = if prismatic {
                        Isometry3::from_parts(
                            Translation3::from(
                                nalgebra::Vector3::from(j.axis.xyz.0) * j.limit.upper,
                            ),
                            UnitQuaternion::identity(),
                        )
                    } else {
                        Isometry3::identity()
                    };
                    let finger = finger || prismatic;
                    stack.push((child, body, in_body * pose(&j.origin) * open, finger));
                }
            }
        }
    }
    if shapes.iter().filter(|s| s.body > 0).count() < DOF {
        return Err(ModelError::Parse(format!(
            "{} collision primitives on the moving links; every link needs one for the collision check",
            shapes.iter().filter(|s| s.body > 0).count()
        )));
    }
    Ok(shapes)
}

/// The parry shape of a URDF primitive, and the rotation from parry's axes to the URDF's.
fn primitive(
    link: &str,
    geometry: &urdf_rs::Geometry,
) -> Result<(SharedShape, Isometry3<f64>), ModelError> {
    let positive = |v: f64, what: &str| -> Result<f32, ModelError> {
        if v.is_finite() && v > 0.0 {
            Ok(v as f32)
        } else {
            Err(ModelError::Parse(format!(
                "link {link}: collision {what} {v} is not a positive length"
            )))
        }
    };
    Ok(match geometry {
        urdf_rs::Geometry::Box { size } => {
            let [x, y, z] = size.0;
            let half = parry3d::math::Vector::new(
                positive(x, "box size")? / 2.0,
                positive(y, "box size")? / 2.0,
                positive(z, "box size")? / 2.0,
            );
            (SharedShape::new(Cuboid::new(half)), Isometry3::identity())
        }
        urdf_rs::Geometry::Cylinder { radius, length } => (
            SharedShape::new(Cylinder::new(
                positive(*length, "cylinder length")? / 2.0,
                positive(*radius, "cylinder radius")?,
            )),
            // URDF cylinders run along z, parry's along y.
            Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_axis_angle(
                    &nalgebra::Vector3::x_axis(),
                    core::f64::consts::FRAC_PI_2,
                ),
            ),
        ),
        urdf_rs::Geometry::Sphere { radius } => (
            SharedShape::new(Ball::new(positive(*radius, "sphere radius")?)),
            Isometry3::identity(),
        ),
        other => {
            return Err(ModelError::Parse(format!(
                "link {link}: collision geometry {} is not a primitive (box, cylinder, sphere); meshes are not checked",
                match other {
                    urdf_rs::Geometry::Capsule { .. } => "capsule",
                    urdf_rs::Geometry::Mesh { .. } => "mesh",
                    _ => "of this kind",
                }
            )));
        }
    })
}
