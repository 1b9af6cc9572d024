//! A fixed 7-DOF serial chain loaded from URDF.
//!
//! Frames: the base frame is the URDF root link's frame; link frame i is the child frame of the
//! i-th revolute joint on the path from the root to the TCP link. Joint i rotates link frame i
//! about `axis` (a unit vector in link frame i) relative to its zero pose
//! `T_{i-1,i}(q) = origin_i * Rot(axis_i, q_i)`. Fixed joints are folded into the origins and
//! into the TCP offset; links off the path (fingers) are held at their joints' zero and lumped,
//! with everything rigidly attached to link i, into body i.

use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};
use std::collections::HashMap;
use std::path::Path;

/// Joints of the arm.
pub const DOF: usize = 7;

/// Why a URDF cannot be used as a 7-DOF arm.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// The file could not be read.
    #[error("{file}: cannot read: {why}")]
    Read {
        /// The file.
        file: String,
        /// The I/O error.
        why: String,
    },
    /// Not a URDF document.
    #[error("not a valid URDF: {0}")]
    Parse(String),
    /// A joint refers to a link the document does not define.
    #[error("joint {joint}: link {link} does not exist")]
    MissingLink {
        /// The joint.
        joint: String,
        /// The missing link.
        link: String,
    },
    /// A link is the child of two joints, or the joints form a loop.
    #[error("link {link}: is the child of more than one joint or part of a loop")]
    Loop {
        /// A link on the loop.
        link: String,
    },
    /// The tree has no single root.
    #[error("the URDF has {count} root links ({names}); exactly one is needed")]
    Roots {
        /// How many.
        count: usize,
        /// Their names.
        names: String,
    },
    /// The requested TCP link is not in the tree.
    #[error("link {0} (the TCP link) does not exist")]
    NoTcpLink(String),
    /// A continuous joint on the arm's path: revolute limits are required.
    #[error("joint {0} is continuous; the arm needs revolute joints with limits")]
    Continuous(String),
    /// A joint type the serial arm model does not support on its path.
    #[error(
        "joint {joint} is {kind}; only revolute and fixed joints may lie between the root and the TCP"
    )]
    Unsupported {
        /// The joint.
        joint: String,
        /// Its type.
        kind: String,
    },
    /// Not seven revolute joints between root and TCP.
    #[error(
        "found {found} revolute joints between the root and the TCP link ({names}); a 7-DOF arm has 7"
    )]
    JointCount {
        /// How many.
        found: usize,
        /// Their names.
        names: String,
    },
    /// A joint's limits or axis are unusable.
    #[error("joint {joint}: {why}")]
    BadJoint {
        /// The joint.
        joint: String,
        /// What is wrong.
        why: String,
    },
}

/// One revolute joint.
#[derive(Debug, Clone, PartialEq)]
pub struct JointModel {
    /// URDF name.
    pub name: String,
    /// Pose of the joint frame at q = 0 in the previous link frame (fixed joints folded in).
    pub origin: Isometry3<f64>,
    /// Rotation axis, unit, in the joint (= child link) frame.
    pub axis: Unit<Vector3<f64>>,
    /// Lower position limit, rad.
    pub lower: f64,
    /// Upper position limit, rad.
    pub upper: f64,
    /// Velocity limit, rad/s (0 when the URDF gives none).
    pub velocity: f64,
    /// Effort limit, Nm (0 when the URDF gives none).
    pub effort: f64,
}

/// Mass properties of one body, in its link frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyInertia {
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass, m, in the link frame.
    pub com: Vector3<f64>,
    /// Inertia about the centre of mass, kg m^2, link-frame axes.
    pub inertia: Matrix3<f64>,
}

impl BodyInertia {
    /// No mass.
    pub const ZERO: Self = Self {
        mass: 0.0,
        com: Vector3::new(0.0, 0.0, 0.0),
        inertia: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// This body and `other` (same frame) as one rigid body.
    pub fn combine(&self, other: &BodyInertia) -> BodyInertia {
        let mass = self.mass + other.mass;
        if mass <= 0.0 {
            return BodyInertia::ZERO;
        }
        let com = (self.com * self.mass + other.com * other.mass) / mass;
        // Parallel-axis theorem: I + m (|d|^2 1 - d d^T) about the new CoM.
        let shift = |b: &BodyInertia| {
            let d = b.com - com;
            b.inertia + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * b.mass
        };
        BodyInertia {
            mass,
            com,
            inertia: shift(self) + shift(other),
        }
    }

    /// The same body described in a frame in which this body's frame has pose `t`.
    pub fn transformed(&self, t: &Isometry3<f64>) -> BodyInertia {
        let r = t.rotation.to_rotation_matrix();
        BodyInertia {
            mass: self.mass,
            com: t.transform_point(&nalgebra::Point3::from(self.com)).coords,
            inertia: r.matrix() * self.inertia * r.matrix().transpose(),
        }
    }
}

/// The arm: seven joints, seven bodies and the TCP offset.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmChain {
    /// Robot name from the URDF.
    pub name: String,
    /// The joints, base to tip.
    pub joints: [JointModel; DOF],
    /// Body i: link i and everything rigidly attached to it.
    pub bodies: [BodyInertia; DOF],
    /// Pose of the TCP frame in link frame 7.
    pub tcp: Isometry3<f64>,
    /// Name of the TCP link.
    pub tcp_link: String,
}

/// A URDF origin (xyz, then roll-pitch-yaw) as an isometry.
pub fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = p.xyz.0;
    let [roll, pitch, yaw] = p.rpy.0;
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(roll, pitch, yaw),
    )
}

fn inertial(link: &urdf_rs::Link) -> BodyInertia {
    let i = &link.inertial;
    let k = &i.inertia;
    let about_com = Matrix3::new(
        k.ixx, k.ixy, k.ixz, k.ixy, k.iyy, k.iyz, k.ixz, k.iyz, k.izz,
    );
    let local = BodyInertia {
        mass: i.mass.value,
        com: Vector3::zeros(),
        inertia: about_com,
    };
    local.transformed(&pose(&i.origin))
}

impl ArmChain {
    /// Loads a URDF file; `tcp_link` names the link whose frame is the TCP.
    pub fn from_urdf_file(path: &Path, tcp_link: &str) -> Result<Self, ModelError> {
        let text = std::fs::read_to_string(path).map_err(|e| ModelError::Read {
            file: path.display().to_string(),
            why: e.to_string(),
        })?;
        Self::from_urdf_str(&text, tcp_link)
    }

    /// Parses a URDF document. Visual and collision meshes (and their `package://` paths) are
    /// not needed and not opened.
    pub fn from_urdf_str(text: &str, tcp_link: &str) -> Result<Self, ModelError> {
        let robot =
            urdf_rs::read_from_string(text).map_err(|e| ModelError::Parse(e.to_string()))?;
        let links: HashMap<&str, &urdf_rs::Link> =
            robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
        let mut parent_joint: HashMap<&str, &urdf_rs::Joint> = HashMap::new();
        for j in &robot.joints {
            for link in [&j.parent.link, &j.child.link] {
                if !links.contains_key(link.as_str()) {
                    return Err(ModelError::MissingLink {
                        joint: j.name.clone(),
                        link: link.clone(),
                    });
                }
            }
            if parent_joint.insert(j.child.link.as_str(), j).is_some() {
                return Err(ModelError::Loop {
                    link: j.child.link.clone(),
                });
            }
        }
        let roots: Vec<&str> = robot
            .links
            .iter()
            .map(|l| l.name.as_str())
            .filter(|l| !parent_joint.contains_key(l))
            .collect();
        if roots.len() != 1 {
            return Err(ModelError::Roots {
                count: roots.len(),
                names: roots.join(", "),
            });
        }
        let root = roots[0];
        // Every link must reach the root by following parents; a link that cannot is on a loop.
        for l in &robot.links {
            let mut at = l.name.as_str();
            for _ in 0..=robot.links.len() {
                match parent_joint.get(at) {
                    Some(j) => at = j.parent.link.as_str(),
                    None => break,
                }
            }
            if at != root {
                return Err(ModelError::Loop {
                    link: l.name.clone(),
                });
            }
        }
        if !links.contains_key(tcp_link) {
            return Err(ModelError::NoTcpLink(tcp_link.to_owned()));
        }
        // Joints on the path root -> TCP, base first.
        let mut path: Vec<&urdf_rs::Joint> = Vec::new();
        let mut at = tcp_link;
        while let Some(j) = parent_joint.get(at) {
            path.push(j);
            at = j.parent.link.as_str();
        }
        path.reverse();
        let mut revolute = Vec::new();
        for j in &path {
            match j.joint_type {
                urdf_rs::JointType::Revolute => revolute.push(*j),
                urdf_rs::JointType::Fixed => {}
                urdf_rs::JointType::Continuous => {
                    return Err(ModelError::Continuous(j.name.clone()));
                }
                ref other => {
                    return Err(ModelError::Unsupported {
                        joint: j.name.clone(),
                        kind: format!("{other:?}").to_lowercase(),
                    });
                }
            }
        }
        if revolute.len() != DOF {
            let names: Vec<&str> = revolute.iter().map(|j| j.name.as_str()).collect();
            return Err(ModelError::JointCount {
                found: revolute.len(),
                names: names.join(", "),
            });
        }

        // Origins with the fixed joints between revolute ones folded in, and the TCP offset.
        let mut origins = Vec::with_capacity(DOF);
        let mut acc = Isometry3::identity();
        for j in &path {
            acc *= pose(&j.origin);
            if j.joint_type == urdf_rs::JointType::Revolute {
                origins.push(acc);
                acc = Isometry3::identity();
            }
        }
        let tcp = acc;

        // Body of every link (0: the fixed base) and the link's pose in that body's frame.
        let revolute_index: HashMap<&str, usize> = revolute
            .iter()
            .enumerate()
            .map(|(i, j)| (j.name.as_str(), i + 1))
            .collect();
        let mut children: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
        for j in &robot.joints {
            children.entry(j.parent.link.as_str()).or_default().push(j);
        }
        let mut bodies = [BodyInertia::ZERO; DOF];
        let mut stack: Vec<(&str, usize, Isometry3<f64>)> = vec![(root, 0, Isometry3::identity())];
        while let Some((link, body, in_body)) = stack.pop() {
            if body > 0 {
                let b = inertial(links[link]).transformed(&in_body);
                bodies[body - 1] = bodies[body - 1].combine(&b);
            }
            for j in children.get(link).into_iter().flatten() {
                match revolute_index.get(j.name.as_str()) {
                    Some(&k) => stack.push((j.child.link.as_str(), k, Isometry3::identity())),
                    // Off-path movable joints (fingers) are held at zero.
                    None => stack.push((j.child.link.as_str(), body, in_body * pose(&j.origin))),
                }
            }
        }

        let mut joints = Vec::with_capacity(DOF);
        for (j, origin) in revolute.iter().zip(origins) {
            let axis = Vector3::from(j.axis.xyz.0);
            let axis = Unit::try_new(axis, 1e-9).ok_or_else(|| ModelError::BadJoint {
                joint: j.name.clone(),
                why: "axis has zero length".into(),
            })?;
            let (lower, upper) = (j.limit.lower, j.limit.upper);
            if !(lower.is_finite() && upper.is_finite() && lower < upper) {
                return Err(ModelError::BadJoint {
                    joint: j.name.clone(),
                    why: format!("limits [{lower}, {upper}] are not a finite interval"),
                });
            }
            let finite_or_zero = |v: f64| if v.is_finite() { v } else { 0.0 };
            joints.push(JointModel {
                name: j.name.clone(),
                origin,
                axis,
                lower,
                upper,
                velocity: finite_or_zero(j.limit.velocity),
                effort: finite_or_zero(j.limit.effort),
            });
        }
        let joints: [JointModel; DOF] = joints.try_into().map_err(|_| ModelError::JointCount {
            found: 0,
            names: String::new(),
        })?;
        Ok(Self {
            name: robot.name,
            joints,
            bodies,
            tcp,
            tcp_link: tcp_link.to_owned(),
        })
    }

    /// Index and name of the first joint outside its limits at `q`, if any.
    pub fn limit_violation(&self, q: &[f64; DOF]) -> Option<(usize, &str)> {
        (0..DOF)
            .find(|&i| !(q[i] >= self.joints[i].lower && q[i] <= self.joints[i].upper))
            .map(|i| (i, self.joints[i].name.as_str()))
    }
}
