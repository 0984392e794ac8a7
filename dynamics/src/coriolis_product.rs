//! Products with the Coriolis matrix of [`crate::coriolis`] without forming it, in O(n):
//! from the same factorization `C = Σ_i J_iᵀ (Y_i J̇_i + B_i J_i)` (Echeandia & Wensing 2021),
//! `B_i = ½ (v_i ×* Y_i − Y_i v_i× + (Y_i v_i)×̄*)`, with `J_i`, `J̇_i` the world-frame
//! Jacobian of body `i` and its derivative (the columns `S_k`, `Ṡ_k` of its supporting joints):
//!
//! - `C w = Σ_i J_iᵀ (Y_i J̇_i w + B_i J_i w)`: a forward pass for `J_i w`, `J̇_i w`, a force
//!   per body, a backward pass summing them over subtrees and projecting on `S_k`;
//! - `Cᵀ w = Σ_i J̇_iᵀ Y_i (J_i w) + J_iᵀ B_iᵀ (J_i w)`: projected on `Ṡ_k` and `S_k`.
//!
//! With `h = Y v`, `B u = ½ (v ×* (Y u) − Y (v × u) + u ×* h)` and, since `(v×* Y)ᵀ = −Y v×`,
//! `(Y v×)ᵀ = −v×* Y` and `(h×̄*)ᵀ = −h×̄*`, `Bᵀ u = ½ (v ×* (Y u) − Y (v × u) − u ×* h)`.
//! The controller needs only such products (control-law.md: Γ = Sᵀ(MṠ + CS) is only ever
//! applied to vectors), a few per step, where forming `C` costs more than all of them.

use crate::data::Data;
use crate::model::{BodyRef, Model};
use crate::spatial::{force_cross, motion_cross, Mat6, Vec6};
use nalgebra::SVector;

/// Fills `h_base`, `h` (every body's world spatial momentum `Y_i v_i`), what the products
/// below need beside forward_kinematics.
pub fn body_momenta<const N: usize, const NV: usize>(_model: &Model<N, NV>, data: &mut Data<N, NV>) {
    data.h_base = data.y_base * data.ov_base;
    for jx in 0..N {
        data.h[jx] = data.y[jx] * data.ov[jx];
    }
}

/// The joints' velocities and velocity-product accelerations under `w`: `J_i w` and `J̇_i w`
/// of the base and of every body (forward pass).
#[inline(always)]
fn forward<const N: usize, const NV: usize>(
    model: &Model<N, NV>,
    data: &Data<N, NV>,
    w: &SVector<f64, NV>,
    with_derivative: bool,
) -> (Vec6, Vec6, [Vec6; N], [Vec6; N]) {
    let (mut ub, mut ab) = (Vec6::zeros(), Vec6::zeros());
    for k in 0..6 {
        ub += data.s(k) * w[k];
        if with_derivative {
            ab += data.ds(k) * w[k];
        }
    }
    let (mut u, mut a) = ([Vec6::zeros(); N], [Vec6::zeros(); N]);
    for jx in 0..N {
        let (up, ap) = match model.bodies[jx].parent {
            BodyRef::Base => (ub, ab),
            BodyRef::Link(k) => (u[k], a[k]),
        };
        let c = 6 + jx;
        u[jx] = up + data.s(c) * w[c];
        if with_derivative {
            a[jx] = ap + data.ds(c) * w[c];
        }
    }
    (ub, ab, u, a)
}

/// `C w` (needs forward_kinematics and body_momenta).
pub fn coriolis_times<const N: usize, const NV: usize>(model: &Model<N, NV>, data: &Data<N, NV>, w: &SVector<f64, NV>) -> SVector<f64, NV> {
    let (ub, ab, u, a) = forward(model, data, w, true);
    // f_i = Y_i J̇_i w + B_i J_i w = Y (a − ½ v × u) + ½ (v ×* (Y u) + u ×* h): two products with Y
    let force = |y: &Mat6, v: &Vec6, h: &Vec6, u: &Vec6, a: &Vec6| {
        y * (a - motion_cross(v, u) * 0.5) + (force_cross(v, &(y * u)) + force_cross(u, h)) * 0.5
    };
    let mut f = [Vec6::zeros(); N];
    for jx in 0..N {
        f[jx] = force(&data.y[jx], &data.ov[jx], &data.h[jx], &u[jx], &a[jx]);
    }
    let mut fb = force(&data.y_base, &data.ov_base, &data.h_base, &ub, &ab);
    let mut out = SVector::<f64, NV>::zeros();
    for jx in (0..N).rev() {
        out[6 + jx] = data.s(6 + jx).dot(&f[jx]);
        let fj = f[jx];
        match model.bodies[jx].parent {
            BodyRef::Base => fb += fj,
            BodyRef::Link(k) => f[k] += fj,
        }
    }
    for k in 0..6 {
        out[k] = data.s(k).dot(&fb);
    }
    out
}

/// `Cᵀ w` (needs forward_kinematics and body_momenta).
pub fn coriolis_transpose_times<const N: usize, const NV: usize>(
    model: &Model<N, NV>,
    data: &Data<N, NV>,
    w: &SVector<f64, NV>,
) -> SVector<f64, NV> {
    let (ub, _, u, _) = forward(model, data, w, false);
    // g_i = Y_i J_i w (projected on Ṡ), e_i = B_iᵀ J_i w (projected on S): two products with Y
    let terms = |y: &Mat6, v: &Vec6, h: &Vec6, u: &Vec6| {
        let yu = y * u;
        (yu, (force_cross(v, &yu) - y * motion_cross(v, u) - force_cross(u, h)) * 0.5)
    };
    let (mut g, mut e) = ([Vec6::zeros(); N], [Vec6::zeros(); N]);
    for jx in 0..N {
        (g[jx], e[jx]) = terms(&data.y[jx], &data.ov[jx], &data.h[jx], &u[jx]);
    }
    let (mut gb, mut eb) = terms(&data.y_base, &data.ov_base, &data.h_base, &ub);
    let mut out = SVector::<f64, NV>::zeros();
    for jx in (0..N).rev() {
        let c = 6 + jx;
        out[c] = data.ds(c).dot(&g[jx]) + data.s(c).dot(&e[jx]);
        let (gj, ej) = (g[jx], e[jx]);
        match model.bodies[jx].parent {
            BodyRef::Base => {
                gb += gj;
                eb += ej;
            }
            BodyRef::Link(k) => {
                g[k] += gj;
                e[k] += ej;
            }
        }
    }
    for k in 0..6 {
        out[k] = data.ds(k).dot(&gb) + data.s(k).dot(&eb);
    }
    out
}
