//! Forward dynamics `v̇ = M⁻¹(τ + τ_ext − C v − g)` and external wrenches.

use crate::crba::crba;
use crate::data::Data;
use crate::kinematics::{body_placement, for_each_support_col, forward_kinematics};
use crate::model::{BodyRef, Model};
use crate::rnea::nonlinear_effects;
use crate::spatial::{join, Vec3};
use crate::state::State;
use nalgebra::SVector;

/// A force and a moment, world frame, the force acting at a point fixed to a body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wrench {
    pub body: BodyRef,
    /// Application point in world coordinates, m.
    pub point: Vec3,
    pub force: Vec3,
    pub moment: Vec3,
}

impl Wrench {
    /// The same wrench as a world spatial force (force; moment about the world origin).
    pub fn to_body_force(&self) -> crate::aba::BodyForce {
        crate::aba::BodyForce { body: self.body, f: join(&self.force, &(self.moment + self.point.cross(&self.force))) }
    }
}

/// `τ += J_pᵀ f + J_ωᵀ m` for a wrench (needs forward_kinematics).
pub fn add_wrench<const N: usize, const NV: usize>(model: &Model<N, NV>, data: &Data<N, NV>, w: &Wrench, tau: &mut SVector<f64, NV>) {
    // the same wrench as a world spatial force about the origin
    let f = w.to_body_force().f;
    for_each_support_col(model, w.body, |k| tau[k] += data.s(k).dot(&f));
}

/// A wrench at the end-effector point (needs forward_kinematics).
pub fn ee_wrench<const N: usize, const NV: usize>(model: &Model<N, NV>, data: &Data<N, NV>, force: Vec3, moment: Vec3) -> Wrench {
    let fr = &model.frames[model.ee];
    let (rk, pk) = body_placement(data, fr.body);
    Wrench { body: fr.body, point: pk + rk * fr.p, force, moment }
}

/// Error of [`forward_dynamics`]: the mass matrix is not positive definite.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SingularMassMatrix;

/// Evaluates forward kinematics at `x`, the mass matrix and `C v + g`, then solves for `v̇`.
/// `tau` is the generalized actuation `[f_b; μ_b; τ]` (body-frame base wrench, joint torques).
pub fn forward_dynamics<const N: usize, const NV: usize>(
    model: &Model<N, NV>,
    data: &mut Data<N, NV>,
    x: &State<N, NV>,
    tau: &SVector<f64, NV>,
    wrenches: &[Wrench],
) -> Result<SVector<f64, NV>, SingularMassMatrix> {
    forward_kinematics(model, data, x);
    crba(model, data);
    nonlinear_effects(model, data);
    let mut rhs = tau - data.nle;
    for w in wrenches {
        add_wrench(model, data, w, &mut rhs);
    }
    let chol = data.m.cholesky().ok_or(SingularMassMatrix)?;
    chol.solve_mut(&mut rhs);
    Ok(rhs)
}

/// Kinetic energy `½ vᵀ M v = ½ Σ v_iᵀ Y_i v_i + ½ Σ armature q̇²` (needs forward_kinematics).
pub fn kinetic_energy<const N: usize, const NV: usize>(model: &Model<N, NV>, data: &Data<N, NV>) -> f64 {
    let mut e = data.ov_base.dot(&(data.y_base * data.ov_base));
    for jx in 0..N {
        e += data.ov[jx].dot(&(data.y[jx] * data.ov[jx])) + model.armature[jx] * data.v[6 + jx].powi(2);
    }
    0.5 * e
}

/// Kinetic plus potential energy `½ vᵀ M v + m g e3·x_g` (needs forward_kinematics and
/// center_of_mass).
pub fn energy<const N: usize, const NV: usize>(model: &Model<N, NV>, data: &Data<N, NV>) -> f64 {
    kinetic_energy(model, data) + model.total_mass * model.gravity * data.com.z
}
