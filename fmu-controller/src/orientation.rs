//! The end-effector orientation error: `e_o = 2 vec(q)` with `q = (w, vec)` the unit
//! quaternion of `R_err = R_e R_edᵀ` (world frame), `w ≥ 0`. It is singularity-free for
//! errors below π, equals the rotation-vector error to first order, and its exact rate is
//! `ė_o = (w I − hat(vec)) Ω`, `Ω = ω_e − R_err ω_ed` the angular velocity of `R_err`.

use crate::types::*;
use dynamics::spatial::hat;

/// Unit quaternion `(w, x, y, z)` of a rotation matrix (Shepperd's method), `w ≥ 0`.
pub fn quaternion(r: &M3) -> (f64, V3) {
    let tr = r.trace();
    let (w, v) = if tr > r[(0, 0)].max(r[(1, 1)]).max(r[(2, 2)]) {
        let s = (1.0 + tr).sqrt() * 2.0;
        (0.25 * s, V3::new(r[(2, 1)] - r[(1, 2)], r[(0, 2)] - r[(2, 0)], r[(1, 0)] - r[(0, 1)]) / s)
    } else if r[(0, 0)] >= r[(1, 1)] && r[(0, 0)] >= r[(2, 2)] {
        let s = (1.0 + r[(0, 0)] - r[(1, 1)] - r[(2, 2)]).sqrt() * 2.0;
        ((r[(2, 1)] - r[(1, 2)]) / s, V3::new(0.25 * s, (r[(0, 1)] + r[(1, 0)]) / s, (r[(0, 2)] + r[(2, 0)]) / s))
    } else if r[(1, 1)] >= r[(2, 2)] {
        let s = (1.0 + r[(1, 1)] - r[(0, 0)] - r[(2, 2)]).sqrt() * 2.0;
        ((r[(0, 2)] - r[(2, 0)]) / s, V3::new((r[(0, 1)] + r[(1, 0)]) / s, 0.25 * s, (r[(1, 2)] + r[(2, 1)]) / s))
    } else {
        let s = (1.0 + r[(2, 2)] - r[(0, 0)] - r[(1, 1)]).sqrt() * 2.0;
        ((r[(1, 0)] - r[(0, 1)]) / s, V3::new((r[(0, 2)] + r[(2, 0)]) / s, (r[(1, 2)] + r[(2, 1)]) / s, 0.25 * s))
    };
    let n = (w * w + v.norm_squared()).sqrt();
    if w < 0.0 {
        (-w / n, -v / n)
    } else {
        (w / n, v / n)
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrientationError {
    pub e: V3,
    pub e_dot: V3,
    /// Rotation angle of `R_err`, rad.
    pub angle: f64,
}

pub fn orientation_error(r_e: &M3, r_ed: &M3, w_e: &V3, w_ed: &V3) -> OrientationError {
    let r_err = r_e * r_ed.transpose();
    let (w, v) = quaternion(&r_err);
    let omega = w_e - r_err * w_ed;
    let e_dot = (M3::identity() * w - hat(&v)) * omega;
    OrientationError { e: v * 2.0, e_dot, angle: 2.0 * v.norm().atan2(w) }
}
