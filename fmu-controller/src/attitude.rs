//! Geometric attitude control on SO(3), eqs (14)–(16).

use crate::types::*;
use dynamics::spatial::{hat, vee};

/// Gains of (16) (Table II).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttitudeGains {
    pub k_r: f64,
    pub k_w: f64,
    /// `Λ̄2`, constant positive definite.
    pub lambda_bar: M3,
}

impl Default for AttitudeGains {
    fn default() -> Self {
        AttitudeGains { k_r: 250.0, k_w: 200.0, lambda_bar: M3::from_diagonal(&V3::new(1.46, 0.36, 1.46)) }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttitudeOut {
    /// (14) `e_R = ½ vee(R_dᵀR_b − R_bᵀR_d)`.
    pub e_r: V3,
    /// (15) `ω̃ = ω_b − ω_d`, with `ω_d = R_bᵀ R_d Ω_d` (body frame).
    pub w_err: V3,
    pub w_d: V3,
    /// `ω̇_d = −hat(ω_b) ω_d + R_bᵀ R_d Ω̇_d`.
    pub w_d_dot: V3,
    /// The closed-loop base acceleration (16) commands: `ω̇_d − Λ̄2⁻¹(k_R e_R + k_ω ω̃)`.
    pub w_b_dot_cmd: V3,
    /// (16) `u2 = Γ22 ω_b + Λ22 ω̇_b,cmd`.
    pub u2: V3,
}

/// (14)–(16); `gamma22_w_b` is the product `Γ22 ω_b` (the law forms it without `Γ22`).
#[allow(clippy::too_many_arguments)] // (14)–(16) take these quantities as the paper names them
pub fn attitude_control(
    gains: &AttitudeGains,
    lambda_bar_inv: &M3,
    r_b: &M3,
    w_b: &V3,
    r_d: &M3,
    big_omega_d: &V3,
    big_omega_d_dot: &V3,
    lambda22: &M3,
    gamma22_w_b: &V3,
) -> AttitudeOut {
    let e_r = vee(&(r_d.transpose() * r_b - r_b.transpose() * r_d));
    let rbt_rd = r_b.transpose() * r_d;
    let w_d = rbt_rd * big_omega_d;
    let w_d_dot = -hat(w_b) * w_d + rbt_rd * big_omega_d_dot;
    let w_err = w_b - w_d;
    let w_b_dot_cmd = w_d_dot - lambda_bar_inv * (e_r * gains.k_r + w_err * gains.k_w);
    let u2 = gamma22_w_b + lambda22 * w_b_dot_cmd;
    AttitudeOut { e_r, w_err, w_d, w_d_dot, w_b_dot_cmd, u2 }
}
