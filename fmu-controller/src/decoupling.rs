//! Inertial decoupling, eqs (3)–(7): `T = [J_g; J_bω; N]`, its closed-form inverse
//! `S = [S1 S2 S3] = [M⁻¹J_gᵀ Λ1, M⁻¹J_bωᵀ Λ22, Zᵀ]`, the blocks of `Λ = SᵀMS` and
//! `Γ = Sᵀ(MṠ + CS)` the controller needs, and `Ṡ` (for `J̇`), following
//! `docs/spec/control-law.md`.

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
    pub gamma23: M3x7,
    pub gamma33: M7,
    /// `M Zᵀ` (13×7) and the Cholesky factor of `Λ33`: `N = Λ33⁻¹ (M Zᵀ)ᵀ` is applied
    /// through them (see [`Decoupling::rho`], [`Decoupling::n`]).
    pub mz: M13x7,
    /// `J_rg`, `J̇_rg` (3×7), which define `Z` and `Ż`.
    pub j_rg: M3x7,
    pub dj_rg: M3x7,
    pub lambda33_chol: nalgebra::Cholesky<f64, nalgebra::Const<7>>,
}

/// Needs forward_kinematics, crba, coriolis and center_of_mass on `data`.
pub fn decouple(model: &AerialManipulator, data: &AerialManipulatorData) -> Option<Decoupling> {
    let m = model.total_mass;
    let cb = com_body(data);
    let mut z = M7x13::zeros();
    z.fixed_view_mut::<7, 3>(0, 0).copy_from(&(-cb.j_rg.transpose()));
    z.fixed_view_mut::<7, 7>(0, 6).copy_from(&M7::identity());
    let mut zdot = M7x13::zeros();
    zdot.fixed_view_mut::<7, 3>(0, 0).copy_from(&(-cb.dj_rg.transpose()));
    // the textbook route, eqs (5)–(7): a Cholesky factorization of M, S2 = M⁻¹J_bωᵀΛ22 with
    // Λ22 = (J_bω M⁻¹ J_bωᵀ)⁻¹, Λ33 = Z M Zᵀ (the law uses the closed forms of
    // [`decouple_closed_form`], tested equal to these)
    let chol = data.m.cholesky()?;
    let mut jbw_t = M13x3::zeros();
    jbw_t.fixed_view_mut::<3, 3>(3, 0).copy_from(&M3::identity());
    let minv_jbw = chol.solve(&jbw_t);
    let lambda22 = minv_jbw.fixed_view::<3, 3>(3, 0).into_owned().try_inverse()?;
    let lambda22 = (lambda22 + lambda22.transpose()) * 0.5;
    let s2 = minv_jbw * lambda22;
    let j_rg = cb.j_rg;
    let mz: M13x7 = data.m * z.transpose();
    let l33: M7 = z * mz;
    let lambda33 = (l33 + l33.transpose()) * 0.5;
    let lambda33_chol = lambda33.cholesky()?;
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
    Some(Decoupling {
        m,
        z,
        zdot,
        s1,
        s2,
        s1dot,
        s2dot,
        lambda22,
        lambda33,
        gamma22,
        gamma23,
        gamma33,
        mz,
        j_rg,
        dj_rg: cb.dj_rg,
        lambda33_chol,
    })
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

/// What the law needs of the transformation, in closed form from the blocks of `M` (no
/// 13×13 factorization): with `v = [v_b; ω_b; q̇]` and the first three columns of `M` equal
/// to `m [I; hat(r_g); J_rgᵀ]`, eliminating `v_b` leaves the Schur complement
/// `M̃ = [[M̃_ωω, M̃_ωq], [M̃_qω, Λ33]]` with `Λ33 = M_qq − m J_rgᵀJ_rg = Z M Zᵀ`, and
/// then, eqs (5)–(7),
/// - `Λ22 = (J_bω M⁻¹ J_bωᵀ)⁻¹ = M̃_ωω − M̃_ωq Λ33⁻¹ M̃_qω`,
/// - `S2 = M⁻¹ J_bωᵀ Λ22 = [−A − J_rg K; I; K]` with `A = M_bω/m`, `K = −Λ33⁻¹ M̃_qω`,
/// - `M Zᵀ = [0; M̃_ωq; Λ33]`, so `N = Λ33⁻¹ Z M = [0, −K, I]`.
///
/// [`decouple`] forms the same quantities with a Cholesky factorization of `M` (tested equal).
#[derive(Clone, Debug)]
pub struct ClosedFormDecoupling {
    pub m: f64,
    pub lambda22: M3,
    pub lambda33: M7,
    pub lambda33_chol: nalgebra::Cholesky<f64, nalgebra::Const<7>>,
    /// `K = −Λ33⁻¹ M̃_qω`: the joint rows of `S2` (and `N = [0, −K, I]`).
    pub k: M7x3,
    pub s2: M13x3,
    /// `J_rg`, `J̇_rg` (3×7), which define `Z` and `Ż`.
    pub j_rg: M3x7,
    pub dj_rg: M3x7,
}

/// Needs forward_kinematics, crba and center_of_mass on `data`. `None` when `M` is not
/// positive definite (Λ33 or Λ22 is not).
pub fn decouple_closed_form(model: &AerialManipulator, data: &AerialManipulatorData) -> Option<ClosedFormDecoupling> {
    let m = model.total_mass;
    let cb = com_body(data);
    let mm = &data.m;
    let j_rg = cb.j_rg;
    let a: M3 = mm.fixed_view::<3, 3>(0, 3) / m;
    // M̃_qω = M_qω − m J_rgᵀ A, M̃_ωω = M_ωω − m Aᵀ A, Λ33 = M_qq − m J_rgᵀ J_rg
    let mt_qw: M7x3 = mm.fixed_view::<7, 3>(6, 3) - (j_rg.transpose() * a) * m;
    let mt_ww: M3 = mm.fixed_view::<3, 3>(3, 3) - a.tr_mul(&a) * m;
    let l33: M7 = mm.fixed_view::<7, 7>(6, 6) - j_rg.tr_mul(&j_rg) * m;
    let lambda33 = (l33 + l33.transpose()) * 0.5;
    let lambda33_chol = lambda33.cholesky()?;
    let k = -lambda33_chol.solve(&mt_qw);
    let l22 = mt_ww + mt_qw.tr_mul(&k);
    let lambda22 = (l22 + l22.transpose()) * 0.5;
    // positive definite (Sylvester): Λ22 and Λ33 both are iff M is
    let minor2 = lambda22[(0, 0)] * lambda22[(1, 1)] - lambda22[(0, 1)] * lambda22[(1, 0)];
    if !(lambda22[(0, 0)] > 0.0 && minor2 > 0.0 && lambda22.determinant() > 0.0) {
        return None;
    }
    let mut s2 = M13x3::zeros();
    s2.fixed_view_mut::<3, 3>(0, 0).copy_from(&(-a - j_rg * k));
    s2.fixed_view_mut::<3, 3>(3, 0).copy_from(&M3::identity());
    s2.fixed_view_mut::<7, 3>(6, 0).copy_from(&k);
    Some(ClosedFormDecoupling { m, lambda22, lambda33, lambda33_chol, k, s2, j_rg, dj_rg: cb.dj_rg })
}

impl ClosedFormDecoupling {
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
    /// `ρ = N v = q̇ − K ω_b`, eq (7).
    pub fn rho(&self, v: &V13) -> V7 {
        v.fixed_rows::<7>(6) - self.k * v.fixed_rows::<3>(3)
    }
    /// `Nᵀ u = [0; −Kᵀ u; u]`.
    pub fn n_transpose_times(&self, u: &V7) -> V13 {
        let mut out = V13::zeros();
        out.fixed_rows_mut::<3>(3).copy_from(&(-self.k.tr_mul(u)));
        out.fixed_rows_mut::<7>(6).copy_from(u);
        out
    }
    /// `Ṡ2 ω` from `y = Ṁ S2 ω`: with `M⁻¹ = S Λ⁻¹ Sᵀ` and `Λ̇22 ω = S2ᵀ y`, the term
    /// `M⁻¹J_bωᵀ Λ̇22 ω` cancels the `S2` part of `M⁻¹ y`, leaving
    /// `Ṡ2 ω = −S1 S1ᵀ y / m − Zᵀ Λ33⁻¹ Z y` and `S1 S1ᵀ = diag(I, 0, 0)`.
    pub fn s2dot_times(&self, mdot_s2w: &V13) -> V13 {
        let mut out = -self.zt_times(&self.lambda33_chol.solve(&self.z_times(mdot_s2w)));
        for i in 0..3 {
            out[i] -= mdot_s2w[i] / self.m;
        }
        out
    }
}
