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
    /// through them (see [`Decoupling::rho`], [`Decoupling::n`]).
    pub mz: M13x7,
    /// `J_rg`, `J̇_rg` (3×7), which define `Z` and `Ż`.
    pub j_rg: M3x7,
    pub dj_rg: M3x7,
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
    // the blocks the law itself uses (S2, Λ22, M Zᵀ, Λ33, factors)
    let lite = decouple_lite(model, data)?;
    let DecouplingLite { chol, minv_jbw, lambda22, s2, mz, lambda33, lambda33_chol, j_rg, .. } = lite;
    // S1 = M⁻¹ J_gᵀ Λ1 with Λ1 = m I (38). The first three columns of M are
    // m [I; hat(r_g); J_rgᵀ] and J_gᵀ = [I; hat(r_g); J_rgᵀ] R_bᵀ, so M⁻¹ J_gᵀ = [R_bᵀ; 0; 0]/m:
    // S1 = [R_bᵀ; 0; 0] and Ṡ1 = [−hat(ω_b) R_bᵀ; 0; 0] in closed form (no solve).
    let rbt = data.base_r.transpose();
    let w_b = V3::new(data.v[3], data.v[4], data.v[5]);
    let mut s1 = M13x3::zeros();
    s1.fixed_view_mut::<3, 3>(0, 0).copy_from(&rbt);
    let mut s1dot = M13x3::zeros();
    s1dot.fixed_view_mut::<3, 3>(0, 0).copy_from(&(-dynamics::spatial::hat(&w_b) * rbt));
    // products with Zᵀ = [−J_rg; 0; I] use its structure: X Zᵀ = X[:, 6..] − X[:, ..3] J_rg
    let times_zt = |x: &M13| -> M13x7 { x.fixed_view::<13, 7>(0, 6) - x.fixed_view::<13, 3>(0, 0) * j_rg };
    let z_times = |x: &M13x7| -> M7 { x.fixed_view::<7, 7>(6, 0) - j_rg.transpose() * x.fixed_view::<3, 7>(0, 0) };
    let cs2 = data.c * s2;
    let gamma22 = s2.transpose() * cs2;
    // Γ23 = Λ22 J_bω M⁻¹ C Zᵀ = S2ᵀ C Zᵀ (J_bω Żᵀ = 0)
    let czt = times_zt(&data.c);
    let gamma23 = s2.transpose() * czt;
    // Γ33 = Z C Zᵀ + Z M Żᵀ, with Żᵀ = [−J̇_rg; 0; 0]: Z M Żᵀ = −(M Zᵀ)ᵀ[:, ..3] J̇_rg
    let gamma33 = z_times(&czt) - mz.fixed_view::<3, 7>(0, 0).transpose() * cb.dj_rg;
    // Λ̇22 = Λ22 J_bω M⁻¹ Ṁ M⁻¹ J_bωᵀ Λ22 ; Ṡ2 = M⁻¹ J_bωᵀ Λ̇22 − M⁻¹ Ṁ M⁻¹ J_bωᵀ Λ22
    let mdot_s2 = cs2 + data.c.tr_mul(&s2); // Ṁ S2 with Ṁ = C + Cᵀ
    let lambda22dot = s2.transpose() * mdot_s2;
    let s2dot = minv_jbw * lambda22dot - chol.solve(&mdot_s2);
    Some(Decoupling { m, z, zdot, s1, s2, s1dot, s2dot, lambda22, lambda33, gamma22, gamma23, gamma33, mz, j_rg, dj_rg: cb.dj_rg, lambda33_chol })
}

impl Decoupling {
    /// `ρ = N v = Λ33⁻¹ Z M v`.
    pub fn rho(&self, v: &V13) -> V7 {
        self.lambda33_chol.solve(&(self.mz.transpose() * v))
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

/// What the law needs of the transformation when products with `C` are taken with vectors
/// only: the Cholesky factor of `M`, `M⁻¹J_bωᵀ`, `Λ22`, `S2`, `M Zᵀ`, `Λ33` and its factor,
/// and `J_rg`, `J̇_rg` (which define `Z`, `Ż`).
pub struct DecouplingLite {
    pub chol: nalgebra::Cholesky<f64, nalgebra::Const<13>>,
    pub minv_jbw: M13x3,
    pub lambda22: M3,
    pub s2: M13x3,
    pub mz: M13x7,
    pub lambda33: M7,
    pub lambda33_chol: nalgebra::Cholesky<f64, nalgebra::Const<7>>,
    pub j_rg: M3x7,
    pub dj_rg: M3x7,
}

/// Needs forward_kinematics, crba and center_of_mass on `data` (the same formulas as
/// [`decouple`], which forms every block as a matrix).
pub fn decouple_lite(_model: &AerialManipulator, data: &AerialManipulatorData) -> Option<DecouplingLite> {
    let cb = com_body(data);
    let chol = data.m.cholesky()?;
    let mut jbw_t = M13x3::zeros();
    jbw_t.fixed_view_mut::<3, 3>(3, 0).copy_from(&M3::identity());
    let minv_jbw = chol.solve(&jbw_t);
    let lambda22 = minv_jbw.fixed_view::<3, 3>(3, 0).into_owned().try_inverse()?;
    let lambda22 = (lambda22 + lambda22.transpose()) * 0.5;
    let s2 = minv_jbw * lambda22;
    let j_rg = cb.j_rg;
    let mz: M13x7 = data.m.fixed_view::<13, 7>(0, 6) - data.m.fixed_view::<13, 3>(0, 0) * j_rg;
    let l33: M7 = mz.fixed_view::<7, 7>(6, 0) - j_rg.transpose() * mz.fixed_view::<3, 7>(0, 0);
    let lambda33 = (l33 + l33.transpose()) * 0.5;
    let lambda33_chol = lambda33.cholesky()?;
    Some(DecouplingLite { chol, minv_jbw, lambda22, s2, mz, lambda33, lambda33_chol, j_rg, dj_rg: cb.dj_rg })
}

impl DecouplingLite {
    /// `X Zᵀ` for a 7×13 `X`.
    pub fn times_zt(&self, x: &M7x13) -> M7 {
        x.fixed_view::<7, 7>(0, 6) - x.fixed_view::<7, 3>(0, 0) * self.j_rg
    }
    /// `Zᵀ w = [−J_rg w; 0; w]`.
    pub fn zt_times(&self, w: &V7) -> V13 {
        let mut out = V13::zeros();
        out.fixed_rows_mut::<3>(0).copy_from(&(-(self.j_rg * w)));
        out.fixed_rows_mut::<7>(6).copy_from(w);
        out
    }
    /// `Żᵀ w = [−J̇_rg w; 0; 0]`.
    pub fn zdot_t_times(&self, w: &V7) -> V13 {
        let mut out = V13::zeros();
        out.fixed_rows_mut::<3>(0).copy_from(&(-(self.dj_rg * w)));
        out
    }
    /// `Z y = y[6..] − J_rgᵀ y[..3]`.
    pub fn z_times(&self, y: &V13) -> V7 {
        y.fixed_rows::<7>(6) - self.j_rg.tr_mul(&y.fixed_rows::<3>(0))
    }
    /// `ρ = Λ33⁻¹ Z M v`.
    pub fn rho(&self, v: &V13) -> V7 {
        self.lambda33_chol.solve(&self.mz.tr_mul(v))
    }
    /// `Nᵀ u = M Zᵀ Λ33⁻¹ u`.
    pub fn n_transpose_times(&self, u: &V7) -> V13 {
        self.mz * self.lambda33_chol.solve(u)
    }
}
