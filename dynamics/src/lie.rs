//! Lie-group integration on SE(3) × Rⁿ (the free-flyer `integrate` of Pinocchio).

use crate::spatial::{hat, Mat3, Vec3};
use crate::state::State;
use nalgebra::SVector;

/// `exp(hat(w))` and the left Jacobian `V(w)` with `exp6([v; w]) = (exp(hat(w)), V(w) v)`.
pub fn so3_exp_and_v(w: &Vec3) -> (Mat3, Mat3) {
    let th2 = w.norm_squared();
    let k = hat(w);
    let k2 = k * k;
    // Series below 1e-4 rad keep full precision (next terms ~ θ⁴/720).
    let (a, b, c) = if th2 < 1e-8 {
        (1.0 - th2 / 6.0 * (1.0 - th2 / 20.0), 0.5 - th2 / 24.0 * (1.0 - th2 / 30.0), 1.0 / 6.0 - th2 / 120.0 * (1.0 - th2 / 42.0))
    } else {
        let th = th2.sqrt();
        let (s, co) = th.sin_cos();
        (s / th, (1.0 - co) / th2, (th - s) / (th2 * th))
    };
    let id = Mat3::identity();
    (id + k * a + k2 * b, id + k * b + k2 * c)
}

/// Re-orthonormalises a rotation matrix (one symmetric polar step; exact to rounding
/// for a matrix already orthonormal to ~1e-8).
pub fn orthonormalize(r: &Mat3) -> Mat3 {
    // R (3I − RᵀR)/2: one Newton step towards the polar factor.
    let e = r.transpose() * r;
    r * (Mat3::identity() * 3.0 - e) * 0.5
}

/// `x ⊕ (dt · dv)`: base pose times `exp6(dt · [v_b; ω_b])`, joints `q + dt · q̇`,
/// velocity unchanged. `dv` is the tangent direction (usually the state's own velocity).
pub fn integrate<const N: usize, const NV: usize>(s: &State<N, NV>, dv: &SVector<f64, NV>, dt: f64) -> State<N, NV> {
    let v = Vec3::new(dv[0], dv[1], dv[2]) * dt;
    let w = Vec3::new(dv[3], dv[4], dv[5]) * dt;
    let (e, vj) = so3_exp_and_v(&w);
    let mut out = *s;
    out.p = s.p + s.r * (vj * v);
    out.r = s.r * e;
    for j in 0..N {
        out.q[j] = s.q[j] + dt * dv[6 + j];
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_is_rotation_and_series_matches() {
        for w in [Vec3::new(0.3, -0.2, 0.9), Vec3::new(1e-5, 2e-5, -1e-5), Vec3::zeros()] {
            let (e, _) = so3_exp_and_v(&w);
            assert!((e.transpose() * e - Mat3::identity()).norm() < 1e-15);
        }
        // continuity across the series switch
        let w = Vec3::new(1.0, 0.5, -0.25).normalize() * 1.0001e-4;
        let w2 = w * (0.9999e-4 / 1.0001e-4);
        let (e1, v1) = so3_exp_and_v(&w);
        let (e2, v2) = so3_exp_and_v(&w2);
        assert!((e1 - e2).norm() < 1e-7 && (v1 - v2).norm() < 1e-7);
    }

    #[test]
    fn orthonormalize_fixes_drift() {
        let (e, _) = so3_exp_and_v(&Vec3::new(0.3, 1.2, -0.4));
        let r = e + Mat3::from_element(1e-9);
        let o = orthonormalize(&r);
        assert!((o.transpose() * o - Mat3::identity()).norm() < 1e-15);
    }
}
