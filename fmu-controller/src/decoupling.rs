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
    /// `M Zᵀ` (13×7) and the Cholesky factor of `Λ33`: `N = Λ33⁻¹ (M Zᵀ)ᵀ` is applied
    /// through them (see [`Decoupling::rho`], [`Decoupling::n_transpose_times`]).
    pub mz: M13x7,
    pub lambda33_chol: nalgebra::Cholesky<f64, nalgebra::Const<7>>,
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
    // products with Zᵀ = [−J_rg; 0; I] use its structure: X Zᵀ = X[:, 6..] − X[:, ..3] J_rg
    let j_rg = cb.j_rg;
    let times_zt = |x: &M13| -> M13x7 { x.fixed_view::<13, 7>(0, 6) - x.fixed_view::<13, 3>(0, 0) * j_rg };
    let z_times = |x: &M13x7| -> M7 { x.fixed_view::<7, 7>(6, 0) - j_rg.transpose() * x.fixed_view::<3, 7>(0, 0) };
    let mz = times_zt(&data.m);
    let mut lambda33 = z_times(&mz);
    lambda33 = (lambda33 + lambda33.transpose()) * 0.5;
    let cs2 = data.c * s2;
    let gamma22 = s2.transpose() * cs2;
    // Γ23 = Λ22 J_bω M⁻¹ C Zᵀ = S2ᵀ C Zᵀ (J_bω Żᵀ = 0)
    let czt = times_zt(&data.c);
    let gamma23 = s2.transpose() * czt;
    // Γ33 = Z C Zᵀ + Z M Żᵀ, with Żᵀ = [−J̇_rg; 0; 0]: Z M Żᵀ = −(M Zᵀ)ᵀ[:, ..3] J̇_rg
    let gamma33 = z_times(&czt) - mz.fixed_view::<3, 7>(0, 0).transpose() * cb.dj_rg;
    let lambda33_chol = lambda33.cholesky()?;
    // Ṡ1 = m (M⁻¹ J̇_gᵀ − M⁻¹ Ṁ M⁻¹ J_gᵀ)
    let s1dot = chol.solve(&(data.djcom.transpose() - mdot * minv_jg)) * m;
    // Λ̇22 = Λ22 J_bω M⁻¹ Ṁ M⁻¹ J_bωᵀ Λ22 ; Ṡ2 = M⁻¹ J_bωᵀ Λ̇22 − M⁻¹ Ṁ M⁻¹ J_bωᵀ Λ22
    let mdot_s2 = mdot * s2;
    let lambda22dot = s2.transpose() * mdot_s2;
    let s2dot = minv_jbw * lambda22dot - chol.solve(&mdot_s2);
    Some(Decoupling { m, z, zdot, s1, s2, s1dot, s2dot, lambda22, lambda33, gamma22, gamma23, gamma33, mz, lambda33_chol })
}

impl Decoupling {
    /// `ρ = N v = Λ33⁻¹ Z M v`.
    pub fn rho(&self, v: &V13) -> V7 {
        self.lambda33_chol.solve(&(self.mz.transpose() * v))
    }

    /// `Nᵀ u = M Zᵀ Λ33⁻¹ u`.
    pub fn n_transpose_times(&self, u: &V7) -> V13 {
        self.mz * self.lambda33_chol.solve(u)
    }

    /// `N = Λ33⁻¹ Z M` (7×13), formed explicitly (tests, diagnostics).
    pub fn n(&self) -> M7x13 {
        self.lambda33_chol.solve(&self.mz.transpose())
    }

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
