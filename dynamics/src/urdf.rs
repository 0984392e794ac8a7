//! Loading a [`Model`] from a plain URDF: one floating base link, revolute / continuous /
//! prismatic / fixed joints, a tree, and an end-effector frame named by the caller.

use crate::model::{Body, BodyRef, Frame, Inertial, JointKind, Model};
use crate::spatial::{rpy, Mat3, Vec3};
use nalgebra::SVector;
use std::fmt;

/// Why a robot description was refused.
#[derive(Debug, Clone, PartialEq)]
pub enum ModelError {
    Io(String),
    Parse(String),
    Structure(String),
    /// A link's mass is negative or not finite.
    Mass {
        link: String,
        mass: f64,
    },
    /// A link's inertia is not symmetric positive definite (or violates the triangle inequality).
    Inertia {
        link: String,
        why: String,
    },
    /// The joint count differs from the one the model is compiled for.
    Dofs {
        expected: usize,
        found: usize,
    },
    UnknownFrame(String),
    Armature {
        joint: String,
        value: f64,
    },
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ModelError::Io(s) => write!(f, "cannot read robot description: {s}"),
            ModelError::Parse(s) => write!(f, "robot description is not valid URDF: {s}"),
            ModelError::Structure(s) => write!(f, "unsupported robot structure: {s}"),
            ModelError::Mass { link, mass } => {
                write!(f, "link '{link}' has an invalid mass {mass} kg (must be finite and >= 0)")
            }
            ModelError::Inertia { link, why } => write!(f, "link '{link}' has an invalid inertia: {why}"),
            ModelError::Dofs { expected, found } => {
                write!(f, "robot has {found} moving joints, this model needs exactly {expected}")
            }
            ModelError::UnknownFrame(s) => write!(f, "no link or frame named '{s}' in the robot description"),
            ModelError::Armature { joint, value } => {
                write!(f, "armature of joint '{joint}' is {value} (must be finite and >= 0)")
            }
        }
    }
}

impl std::error::Error for ModelError {}

fn v3(v: &urdf_rs::Vec3) -> Vec3 {
    Vec3::new(v.0[0], v.0[1], v.0[2])
}

/// Largest |coordinate| of an origin, m: beyond it products of lengths and masses leave
/// the range where the outputs stay finite (and no robot is a kilometre long).
pub const MAX_ORIGIN: f64 = 1e3;

/// An origin's rotation and translation; `what` names it in the error ("joint 'lwr_a1'").
fn pose(p: &urdf_rs::Pose, what: &str) -> Result<(Mat3, Vec3), ModelError> {
    let (xyz, rpy_) = (v3(&p.xyz), v3(&p.rpy));
    if let Some(x) = xyz.iter().find(|x| !(x.abs() <= MAX_ORIGIN)) {
        return Err(ModelError::Structure(format!("{what} has origin xyz coordinate {x:e} (must be finite, |x| <= {MAX_ORIGIN} m)")));
    }
    if let Some(a) = rpy_.iter().find(|a| !a.is_finite()) {
        return Err(ModelError::Structure(format!("{what} has origin rpy angle {a} (must be finite)")));
    }
    Ok((rpy(rpy_[0], rpy_[1], rpy_[2]), xyz))
}

fn inertial_of(link: &urdf_rs::Link) -> Result<Inertial, ModelError> {
    let i = &link.inertial;
    let m = i.mass.value;
    if !m.is_finite() || m < 0.0 {
        return Err(ModelError::Mass { link: link.name.clone(), mass: m });
    }
    let t = &i.inertia;
    let local = Mat3::new(t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz);
    if local.iter().any(|x| !x.is_finite()) {
        return Err(ModelError::Inertia { link: link.name.clone(), why: "non-finite entry".into() });
    }
    let is_zero = local.iter().all(|x| *x == 0.0);
    if m > 0.0 || !is_zero {
        let eig = local.symmetric_eigenvalues();
        let (mut e0, mut e1, mut e2) = (eig[0], eig[1], eig[2]);
        if e0 > e1 {
            std::mem::swap(&mut e0, &mut e1);
        }
        if e1 > e2 {
            std::mem::swap(&mut e1, &mut e2);
        }
        if e0 > e1 {
            std::mem::swap(&mut e0, &mut e1);
        }
        if e0 <= 0.0 {
            return Err(ModelError::Inertia {
                link: link.name.clone(),
                why: format!("not positive definite (smallest principal moment {e0:e} kg m^2)"),
            });
        }
        if e0 + e1 < e2 * (1.0 - 1e-9) {
            return Err(ModelError::Inertia {
                link: link.name.clone(),
                why: format!("principal moments {e0:e}, {e1:e}, {e2:e} violate the triangle inequality"),
            });
        }
    }
    let (r, p) = pose(&i.origin, &format!("the inertial of link '{}'", link.name))?;
    Ok(Inertial { mass: m, com: p, inertia: r * local * r.transpose() })
}

impl<const N: usize, const NV: usize> Model<N, NV> {
    /// Reads a URDF file; see [`Model::from_urdf_str`].
    pub fn from_urdf_file(path: &std::path::Path, ee_frame: &str, armature: &SVector<f64, N>) -> Result<Self, ModelError> {
        let text = std::fs::read_to_string(path).map_err(|e| ModelError::Io(format!("{}: {e}", path.display())))?;
        Self::from_urdf_str(&text, ee_frame, armature)
    }

    /// Parses a URDF. The root link is the floating base; every link becomes a frame;
    /// `ee_frame` names the end-effector link; `armature[j]` is added to `M[6+j, 6+j]`.
    pub fn from_urdf_str(text: &str, ee_frame: &str, armature: &SVector<f64, N>) -> Result<Self, ModelError> {
        let robot = urdf_rs::read_from_string(text).map_err(|e| ModelError::Parse(e.to_string()))?;
        let link_index = |name: &str| robot.links.iter().position(|l| l.name == name);
        for j in &robot.joints {
            for l in [&j.parent.link, &j.child.link] {
                if link_index(l).is_none() {
                    return Err(ModelError::Structure(format!("joint '{}' refers to unknown link '{l}'", j.name)));
                }
            }
        }
        let roots: Vec<&urdf_rs::Link> = robot.links.iter().filter(|l| !robot.joints.iter().any(|j| j.child.link == l.name)).collect();
        if roots.len() != 1 {
            return Err(ModelError::Structure(format!("expected exactly one root link, found {}", roots.len())));
        }
        let root = roots[0];
        let mut base = inertial_of(root)?;
        let mut bodies: Vec<Body> = Vec::new();
        let mut frames = vec![Frame { name: root.name.clone(), body: BodyRef::Base, r: Mat3::identity(), p: Vec3::zeros() }];
        // Depth-first traversal of pending joints: (joint, body of its parent link, pose of
        // the parent link in that body). A body is created when its joint is popped, so
        // bodies come out in preorder and every subtree is a contiguous index range.
        let joints_of = |link: &str| -> Vec<&urdf_rs::Joint> { robot.joints.iter().filter(|j| j.parent.link == link).rev().collect() };
        let mut stack: Vec<(&urdf_rs::Joint, BodyRef, Mat3, Vec3)> =
            joints_of(&root.name).into_iter().map(|j| (j, BodyRef::Base, Mat3::identity(), Vec3::zeros())).collect();
        let mut visited = 1usize;
        while let Some((j, body, lr, lp)) = stack.pop() {
            let child = &robot.links[link_index(&j.child.link).unwrap()];
            visited += 1;
            if visited > robot.links.len() {
                return Err(ModelError::Structure("the links do not form a tree".into()));
            }
            let (jr, jp) = pose(&j.origin, &format!("joint '{}'", j.name))?;
            let (pr, pp) = (lr * jr, lp + lr * jp);
            let inertial = inertial_of(child)?;
            let (cb, cr, cp) = match j.joint_type {
                urdf_rs::JointType::Fixed => {
                    match body {
                        BodyRef::Base => base.merge(&inertial, &pr, &pp),
                        BodyRef::Link(b) => bodies[b].inertial.merge(&inertial, &pr, &pp),
                    }
                    frames.push(Frame { name: child.name.clone(), body, r: pr, p: pp });
                    (body, pr, pp)
                }
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous | urdf_rs::JointType::Prismatic => {
                    let axis = v3(&j.axis.xyz);
                    if !(axis.norm() > 1e-12) || !axis.iter().all(|a| a.is_finite()) {
                        return Err(ModelError::Structure(format!("joint '{}' has a zero or non-finite axis {axis:?}", j.name)));
                    }
                    let kind = if j.joint_type == urdf_rs::JointType::Prismatic { JointKind::Prismatic } else { JointKind::Revolute };
                    let (lower, upper) = if j.joint_type == urdf_rs::JointType::Continuous {
                        (f64::NEG_INFINITY, f64::INFINITY)
                    } else {
                        (j.limit.lower, j.limit.upper)
                    };
                    let idx = bodies.len();
                    bodies.push(Body {
                        name: child.name.clone(),
                        joint_name: j.name.clone(),
                        parent: body,
                        kind,
                        axis: axis.normalize(),
                        axis_hat: crate::spatial::hat(&axis.normalize()),
                        axis_hat2: crate::spatial::hat(&axis.normalize()) * crate::spatial::hat(&axis.normalize()),
                        aligned: {
                            let a = axis.normalize();
                            (0..3).find(|&k| (a[k].abs() - 1.0).abs() < 1e-15).map(|k| (k, a[k].signum()))
                        },
                        placement_identity: pr == Mat3::identity(),
                        placement_r: pr,
                        placement_p: pp,
                        inertial,
                        lower,
                        upper,
                        effort: j.limit.effort,
                        velocity: j.limit.velocity,
                    });
                    let b = BodyRef::Link(idx);
                    frames.push(Frame { name: child.name.clone(), body: b, r: Mat3::identity(), p: Vec3::zeros() });
                    (b, Mat3::identity(), Vec3::zeros())
                }
                ref other => {
                    return Err(ModelError::Structure(format!("joint '{}' has unsupported type {other:?}", j.name)));
                }
            };
            for cj in joints_of(&child.name) {
                stack.push((cj, cb, cr, cp));
            }
        }
        if visited != robot.links.len() {
            return Err(ModelError::Structure("the links do not form a tree".into()));
        }
        if bodies.len() != N {
            return Err(ModelError::Dofs { expected: N, found: bodies.len() });
        }
        for (j, b) in bodies.iter().enumerate() {
            let a = armature[j];
            if !a.is_finite() || a < 0.0 {
                return Err(ModelError::Armature { joint: b.joint_name.clone(), value: a });
            }
        }
        let ee = frames.iter().position(|f| f.name == ee_frame).ok_or_else(|| ModelError::UnknownFrame(ee_frame.to_string()))?;
        let total: f64 = base.mass + bodies.iter().map(|b| b.inertial.mass).sum::<f64>();
        if !(total > 0.0) {
            return Err(ModelError::Structure(format!("the robot's total mass is {total} kg (must be > 0)")));
        }
        let bodies: [Body; N] = bodies.try_into().map_err(|_| ModelError::Dofs { expected: N, found: 0 })?;
        Ok(Model::new(robot.name.clone(), root.name.clone(), base, bodies, frames, ee, *armature))
    }
}

impl crate::AerialManipulator {
    /// The robot of the `robotDescription` parameter shared by both FMUs: an empty string
    /// means the URDF bundled in the FMU's `resources/` (or, when the importer did not unpack
    /// them, the identical copy compiled in); otherwise a path to a URDF file. Returns the
    /// model and where it came from.
    pub fn from_description(
        robot_description: &str,
        resources: Option<&std::path::Path>,
        armature: &SVector<f64, 7>,
    ) -> Result<(Self, String), ModelError> {
        if robot_description.is_empty() {
            if let Some(p) = resources.map(|r| r.join("aerial_manipulator.urdf")).filter(|p| p.is_file()) {
                return Ok((Self::from_urdf_file(&p, crate::EE_FRAME, armature)?, p.display().to_string()));
            }
            return Ok((Self::from_urdf_str(crate::BUNDLED_URDF, crate::EE_FRAME, armature)?, "built-in aerial_manipulator.urdf".into()));
        }
        let p = std::path::Path::new(robot_description);
        Ok((Self::from_urdf_file(p, crate::EE_FRAME, armature)?, p.display().to_string()))
    }
}
