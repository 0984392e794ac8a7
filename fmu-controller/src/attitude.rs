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
    // (14): `spatial::vee` takes the skew part, `vee(A) = ½ (A − Aᵀ)^∨`, so with
    // `A = R_dᵀR_b` (and `Aᵀ = R_bᵀR_d`) it is exactly `½ (R_dᵀR_b − R_bᵀR_d)^∨`
    let e_r = vee(&(r_d.transpose() * r_b));
    let rbt_rd = r_b.transpose() * r_d;
    let w_d = rbt_rd * big_omega_d;
    let w_d_dot = -hat(w_b) * w_d + rbt_rd * big_omega_d_dot;
    let w_err = w_b - w_d;
    let w_b_dot_cmd = w_d_dot - lambda_bar_inv * (e_r * gains.k_r + w_err * gains.k_w);
    let u2 = gamma22_w_b + lambda22 * w_b_dot_cmd;
    AttitudeOut { e_r, w_err, w_d, w_d_dot, w_b_dot_cmd, u2 }
}

#[cfg(test)]
mod tests {
    use super::*;

    // the elementary rotations written out (not the library's), as in a textbook
    fn rz(a: f64) -> M3 {
        let (s, c) = a.sin_cos();
        M3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
    }
    fn rx(a: f64) -> M3 {
        let (s, c) = a.sin_cos();
        M3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
    }
    fn ry(a: f64) -> M3 {
        let (s, c) = a.sin_cos();
        M3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
    }

    /// (14) worked by hand. `R_d = I`, `R_b = R_z(θ)`: `R_dᵀR_b − R_bᵀR_d = R_z(θ) − R_z(−θ)`
    /// has `2 sin θ` in (1,0) and `−2 sin θ` in (0,1), so `e_R = ½ (0, 0, 2 sin θ) = (0, 0, sin θ)`.
    /// `R_d = R_x(α)`, `R_b = R_x(α + θ)`: `R_dᵀR_b = R_x(θ)`, `e_R = (sin θ, 0, 0)`.
    /// `R_d = R_y(β)`, `R_b = I`: `R_dᵀR_b = R_y(−β)`, whose (0,2) entry is `−sin β` and (2,0)
    /// `sin β`; `(·)^∨` of the skew matrix `R_y(−β) − R_y(β)` has y-component `(0,2) = −2 sin β`,
    /// so `e_R = (0, −sin β, 0)`.
    #[test]
    fn e_r_equals_the_hand_worked_values_of_eq_14() {
        let gains = AttitudeGains::default();
        let eval = |r_b: &M3, r_d: &M3| {
            let z = V3::zeros();
            attitude_control(&gains, &M3::identity(), r_b, &z, r_d, &z, &z, &M3::identity(), &z).e_r
        };
        let (th, al, be) = (0.3_f64, 0.7_f64, 0.4_f64);
        let cases = [
            (rz(th), M3::identity(), V3::new(0.0, 0.0, th.sin())),
            (rx(al + th), rx(al), V3::new(th.sin(), 0.0, 0.0)),
            (M3::identity(), ry(be), V3::new(0.0, -be.sin(), 0.0)),
        ];
        for (r_b, r_d, want) in cases {
            let got = eval(&r_b, &r_d);
            assert!((got - want).norm() < 1e-15, "e_R = {got:?}, by hand {want:?}");
        }
        // numbers written out: sin 0.3 = 0.29552020666133955
        assert!((eval(&rz(0.3), &M3::identity())[2] - 0.295_520_206_661_339_55).abs() < 1e-15);
    }

    /// With `e_R` and `ω̃` of the hand example, (16) commands `ω̇_b = −Λ̄2⁻¹ (k_R e_R + k_ω ω̃)`:
    /// at rest, `R_b = R_z(0.3)`, `R_d = I`, Table II gains, the z-row is
    /// `−250 sin 0.3 / 1.46 = −50.6027751132...` rad/s².
    #[test]
    fn commanded_acceleration_of_eq_16_by_hand() {
        let gains = AttitudeGains::default();
        let lbi = gains.lambda_bar.try_inverse().unwrap();
        let z = V3::zeros();
        let out = attitude_control(&gains, &lbi, &rz(0.3), &z, &M3::identity(), &z, &z, &M3::identity(), &z);
        let want = -250.0 * 0.3_f64.sin() / 1.46;
        assert!((out.w_b_dot_cmd[2] - want).abs() < 1e-12, "{} vs {want}", out.w_b_dot_cmd[2]);
        assert!((want + 50.602_775_113).abs() < 1e-8);
    }
}
