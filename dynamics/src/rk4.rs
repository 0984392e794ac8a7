//! Fixed-step fourth-order Runge–Kutta on SE(3) × Rⁿ (Runge–Kutta–Munthe-Kaas).
//!
//! The base pose evolves as `x(t) = x₀ exp(Θ(t))` with the body twist `ξ`, so
//! `Θ̇ = dexp⁻¹_{−Θ}(ξ) = ξ + ½ [Θ, ξ] + 1/12 [Θ, [Θ, ξ]] + O(Θ³)`; truncated there, RK4 in
//! `Θ` is fourth-order on the group. Joints and velocities are Euclidean. The rotation is
//! re-orthonormalised after every step.

use crate::lie::{integrate, orthonormalize};
use crate::spatial::{motion_cross, Vec6};
use crate::state::State;
use nalgebra::SVector;

fn base_twist<const NV: usize>(v: &SVector<f64, NV>) -> Vec6 {
    v.fixed_rows::<6>(0).into_owned()
}

/// `dexp⁻¹_{−Θ}(ξ)` to the order RK4 needs, applied to the base part of `xi`.
fn dexp_inv<const NV: usize>(theta: &Vec6, xi: &SVector<f64, NV>) -> SVector<f64, NV> {
    let b = base_twist(xi);
    let ad1 = motion_cross(theta, &b);
    let ad2 = motion_cross(theta, &ad1);
    let mut out = *xi;
    out.fixed_rows_mut::<6>(0).copy_from(&(b + ad1 * 0.5 + ad2 * (1.0 / 12.0)));
    out
}

/// Most RK4 substeps one interval may take (about 0.4 s of 4-ABA steps on the development
/// machine): the plant refuses a longer step, the controller's prediction a longer interval.
pub const MAX_SUBSTEPS: f64 = 1e5;

/// The number of equal substeps of at most `max_step` (and at least `min`) for an interval
/// `h`: the rule the plant integrates by, and the controller predicts by.
pub fn substeps(h: f64, max_step: f64, min: f64) -> f64 {
    ((h / max_step) * (1.0 - 1e-12)).ceil().max(min)
}

/// One RK4 step of `(x, v)` with `v̇ = f(x)` (`f` sees the stage state, velocity included).
pub fn rk4_step<const N: usize, const NV: usize, E>(
    x: &State<N, NV>,
    h: f64,
    mut f: impl FnMut(&State<N, NV>) -> Result<SVector<f64, NV>, E>,
) -> Result<State<N, NV>, E> {
    rk4_step_timed(x, h, |_, s| f(s))
}

/// One RK4 step of `(x, v)` with a time-varying `v̇ = f(τ, x)`, `τ ∈ {0, h/2, h/2, h}` the
/// stage's offset from the start of the step (for inputs that are not held, e.g. a lag).
pub fn rk4_step_timed<const N: usize, const NV: usize, E>(
    x: &State<N, NV>,
    h: f64,
    mut f: impl FnMut(f64, &State<N, NV>) -> Result<SVector<f64, NV>, E>,
) -> Result<State<N, NV>, E> {
    // stage i: tangent increment Θ_i (generalized, base part in se(3)), velocity v_i
    let stage = |theta: &SVector<f64, NV>, v: SVector<f64, NV>| {
        let mut s = integrate(x, theta, 1.0);
        s.v = v;
        s
    };
    let v0 = x.v;
    let a1 = f(0.0, x)?;
    let k1 = v0; // Θ = 0: dexp⁻¹ is the identity
    let th2 = k1 * (0.5 * h);
    let v2 = v0 + a1 * (0.5 * h);
    let a2 = f(0.5 * h, &stage(&th2, v2))?;
    let k2 = dexp_inv(&base_twist(&th2), &v2);
    let th3 = k2 * (0.5 * h);
    let v3 = v0 + a2 * (0.5 * h);
    let a3 = f(0.5 * h, &stage(&th3, v3))?;
    let k3 = dexp_inv(&base_twist(&th3), &v3);
    let th4 = k3 * h;
    let v4 = v0 + a3 * h;
    let a4 = f(h, &stage(&th4, v4))?;
    let k4 = dexp_inv(&base_twist(&th4), &v4);
    let theta = (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
    let mut out = integrate(x, &theta, 1.0);
    out.r = orthonormalize(&out.r);
    out.v = v0 + (a1 + a2 * 2.0 + a3 * 2.0 + a4) * (h / 6.0);
    Ok(out)
}
