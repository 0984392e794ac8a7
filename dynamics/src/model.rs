//! The immutable robot model: a floating base and `N` one-degree-of-freedom joints.
//!
//! Bodies are numbered `0..N` in topological order (a parent comes before its children);
//! body `j` is moved by joint `j`, whose velocity is entry `6 + j` of `v = [v_b; ω_b; q̇]`.
//! Fixed joints are merged into their parent body (as Pinocchio does).

use crate::spatial::{Mat3, Vec3};
use nalgebra::SVector;

/// Standard gravity used throughout (`g = 9.81 m/s²`, world z up).
pub const STANDARD_GRAVITY: f64 = 9.81;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    Revolute,
    Prismatic,
}

/// Mass properties in a body frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Inertial {
    pub mass: f64,
    /// Centre of mass in the body frame.
    pub com: Vec3,
    /// Rotational inertia about the CoM, body axes.
    pub inertia: Mat3,
}

impl Inertial {
    pub fn zero() -> Self {
        Inertial { mass: 0.0, com: Vec3::zeros(), inertia: Mat3::zeros() }
    }

    /// Adds `other`, given in a frame at `(r, p)` relative to this body frame.
    pub fn merge(&mut self, other: &Inertial, r: &Mat3, p: &Vec3) {
        let m = self.mass + other.mass;
        if m <= 0.0 {
            return;
        }
        let c2 = p + r * other.com;
        let c = (self.com * self.mass + c2 * other.mass) / m;
        let shift = |mass: f64, d: Vec3| (Mat3::identity() * d.norm_squared() - d * d.transpose()) * mass;
        let i = self.inertia + shift(self.mass, self.com - c) + r * other.inertia * r.transpose() + shift(other.mass, c2 - c);
        *self = Inertial { mass: m, com: c, inertia: i };
    }
}

/// Where a body sits: the floating base or one of the joint-driven bodies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BodyRef {
    Base,
    Link(usize),
}

/// One joint-driven body.
#[derive(Clone, Debug)]
pub struct Body {
    pub name: String,
    pub joint_name: String,
    pub parent: BodyRef,
    pub kind: JointKind,
    /// Unit joint axis in the joint frame.
    pub axis: Vec3,
    /// `hat(axis)` and `hat(axis)²` (for Rodrigues without products at run time).
    pub axis_hat: Mat3,
    pub axis_hat2: Mat3,
    /// `Some((k, sign))` when the axis is `sign · e_k` (a column rotation replaces Rodrigues).
    pub aligned: Option<(usize, f64)>,
    /// The joint placement rotation is the identity.
    pub placement_identity: bool,
    /// Joint frame relative to the parent body frame (at `q = 0`, the body frame).
    pub placement_r: Mat3,
    pub placement_p: Vec3,
    pub inertial: Inertial,
    pub lower: f64,
    pub upper: f64,
    pub effort: f64,
    pub velocity: f64,
}

/// A frame fixed to a body (the end-effector, or any merged link).
#[derive(Clone, Debug)]
pub struct Frame {
    pub name: String,
    pub body: BodyRef,
    pub r: Mat3,
    pub p: Vec3,
}

/// Immutable model. `NV = N + 6` (checked at compile time).
#[derive(Clone, Debug)]
pub struct Model<const N: usize, const NV: usize> {
    pub name: String,
    pub base_name: String,
    pub base: Inertial,
    pub bodies: [Body; N],
    pub frames: Vec<Frame>,
    /// Index into `frames` of the end-effector frame.
    pub ee: usize,
    /// Reflected rotor inertia added to the joint diagonal of M, kg m² (or kg).
    pub armature: SVector<f64, N>,
    pub gravity: f64,
    pub total_mass: f64,
    /// `support[k][j]`: joint `j` moves body `k` (j is k or an ancestor of k).
    pub support: [[bool; N]; N],
    /// Bodies of the subtree of `j` are `j..subtree_end[j]` (topological DFS order).
    pub subtree_end: [usize; N],
}

impl<const N: usize, const NV: usize> Model<N, NV> {
    const SIZES_OK: () = assert!(NV == N + 6, "NV must equal N + 6");

    /// Builds a model from its parts; bodies must be in DFS order (parents first).
    pub fn new(
        name: String,
        base_name: String,
        base: Inertial,
        bodies: [Body; N],
        frames: Vec<Frame>,
        ee: usize,
        armature: SVector<f64, N>,
    ) -> Self {
        #[allow(clippy::let_unit_value)] // evaluating the const is the compile-time size check
        let _ = Self::SIZES_OK;
        let mut support = [[false; N]; N];
        for k in 0..N {
            let mut b = BodyRef::Link(k);
            while let BodyRef::Link(j) = b {
                assert!(j <= k, "bodies must be in topological order");
                support[k][j] = true;
                b = bodies[j].parent;
            }
        }
        let mut subtree_end = [0; N];
        for j in 0..N {
            let mut e = j + 1;
            while e < N && support[e][j] {
                e += 1;
            }
            subtree_end[j] = e;
        }
        let total_mass = base.mass + bodies.iter().map(|b| b.inertial.mass).sum::<f64>();
        Model { name, base_name, base, bodies, frames, ee, armature, gravity: STANDARD_GRAVITY, total_mass, support, subtree_end }
    }

    /// Frame index by name.
    pub fn frame(&self, name: &str) -> Option<usize> {
        self.frames.iter().position(|f| f.name == name)
    }

    /// Does joint `j` move `body`?
    #[inline]
    pub fn supports(&self, body: BodyRef, j: usize) -> bool {
        match body {
            BodyRef::Base => false,
            BodyRef::Link(k) => self.support[k][j],
        }
    }

    pub fn joint_names(&self) -> impl Iterator<Item = &str> {
        self.bodies.iter().map(|b| b.joint_name.as_str())
    }
}
