//! Inertial decoupling, eqs (3)–(7): `T = [J_g; J_bω; N]`, its closed-form inverse
//! `S = [S1 S2 S3] = [M⁻¹J_gᵀ Λ1, M⁻¹J_bωᵀ Λ22, Zᵀ]`, the blocks of `Λ = SᵀMS` and
//! `Γ = Sᵀ(MṠ + CS)` the controller needs, and `Ṡ` (for `J̇`), following
//! `shared/spec/control-law.md`.

use crate::types::*;
use dynamics::{com_body, AerialManipulator, AerialManipulatorData};

/// Everything of the transformation at one state.
#[derive(Clone, Debug)]
pub struct Decoupling {
    pub m: f64,
    /// Nullspace base `Z = [−J_rgᵀ, 0, I]` (7×13) and `Ż = [−J̇_rgᵀ, 0, 0]`.
    pub z: M7x13,
    pub zdot: M7x13,
    pub s1: M13x3,
    pub s2: M13x3,
    pub s1dot: M13x3,
    pub s2dot: M13x3,
    /// `Λ22 = (J_bω M⁻¹ J_bωᵀ)⁻¹`, `Λ33 = Z M Zᵀ`.
    pub lambda22: M3,
    pub lambda33: M7,
    pub gamma22: M3,
    pub gamma23: SMatrix3x7,
    pub gamma33: M7,
    /// `N = Λ33⁻¹ Z M` (7×13), so `ρ = N v`.
    pub n: M7x13,
}

pub type SMatrix3x7 = M3x7;

/// Needs forward_kinematics, crba, coriolis and center_of_mass on `data`.
pub fn decouple(model: &AerialManipulator, data: &AerialManipulatorData) -> Option<Decoupling> {
    let m = model.total_mass;
    let cb = com_body(data);
    let mut z = M7x13::zeros();
    z.fixed_view_mut::<7, 3>(0, 0).copy_from(&(-cb.j_rg.transpose()));
    z.fixed_view_mut::<7, 7>(0, 6).copy_from(&M7::identity());
    let mut zdot = M7x13::zeros();
    zdot.fixed_view_mut::<7, 3>(0, 0).copy_from(&(-cb.dj_rg.transpose()));
    let chol = data.m.cholesky()?;
    let mdot = data.c + data.c.transpose();
    // S1 = M⁻¹ J_gᵀ Λ1 with Λ1 = m I (38)
    let minv_jg = chol.solve(&data.jcom.transpose());
    let s1 = minv_jg * m;
    // S2 = M⁻¹ J_bωᵀ Λ22: J_bωᵀ selects columns 3..6 of M⁻¹
    let mut jbw_t = M13x3::zeros();
    jbw_t.fixed_view_mut::<3, 3>(3, 0).copy_from(&M3::identity());
    let minv_jbw = chol.solve(&jbw_t);
    let lambda22 = minv_jbw.fixed_view::<3, 3>(3, 0).into_owned().try_inverse()?;
    let lambda22 = (lambda22 + lambda22.transpose()) * 0.5;
    let s2 = minv_jbw * lambda22;
    let zt = z.transpose();
    let mz = data.m * zt;
    let lambda33 = z * mz;
    let cs2 = data.c * s2;
    let gamma22 = s2.transpose() * cs2;
    // Γ23 = Λ22 J_bω M⁻¹ C Zᵀ = S2ᵀ C Zᵀ (J_bω Żᵀ = 0)
    let gamma23 = s2.transpose() * (data.c * zt);
    let gamma33 = z * (data.c * zt) + mz.transpose() * zdot.transpose();
    let n = lambda33.cholesky()?.solve(&mz.transpose());
    // Ṡ1 = m (M⁻¹ J̇_gᵀ − M⁻¹ Ṁ M⁻¹ J_gᵀ)
    let s1dot = chol.solve(&(data.djcom.transpose() - mdot * minv_jg)) * m;
    // Λ̇22 = Λ22 J_bω M⁻¹ Ṁ M⁻¹ J_bωᵀ Λ22 ; Ṡ2 = M⁻¹ J_bωᵀ Λ̇22 − M⁻¹ Ṁ M⁻¹ J_bωᵀ Λ22
    let mdot_s2 = mdot * s2;
    let lambda22dot = s2.transpose() * mdot_s2;
    let s2dot = minv_jbw * lambda22dot - chol.solve(&mdot_s2);
    Some(Decoupling { m, z, zdot, s1, s2, s1dot, s2dot, lambda22, lambda33, gamma22, gamma23, gamma33, n })
}

impl Decoupling {
    /// `S = T⁻¹` as one 13×13 matrix (for tests and diagnostics).
    pub fn s(&self) -> M13 {
        let mut s = M13::zeros();
        s.fixed_view_mut::<13, 3>(0, 0).copy_from(&self.s1);
        s.fixed_view_mut::<13, 3>(0, 3).copy_from(&self.s2);
        s.fixed_view_mut::<13, 7>(0, 6).copy_from(&self.z.transpose());
        s
    }

    /// `Ṡ` as one 13×13 matrix.
    pub fn sdot(&self) -> M13 {
        let mut s = M13::zeros();
        s.fixed_view_mut::<13, 3>(0, 0).copy_from(&self.s1dot);
        s.fixed_view_mut::<13, 3>(0, 3).copy_from(&self.s2dot);
        s.fixed_view_mut::<13, 7>(0, 6).copy_from(&self.zdot.transpose());
        s
    }
}
