//! Recursive Newton–Euler in the world frame: `τ = M v̇ + C v + g` in O(n).

use crate::data::Data;
use crate::model::{BodyRef, Model};
use crate::spatial::{force_cross, Vec6};
use nalgebra::SVector;

/// Inverse dynamics `M a + C v + g` (needs forward_kinematics for the state's `v`).
pub fn rnea<const N: usize, const NV: usize>(
    model: &Model<N, NV>,
    data: &mut Data<N, NV>,
    a: &SVector<f64, NV>,
    out: &mut SVector<f64, NV>,
) {
    // Gravity as a fictitious upward acceleration of the world.
    let ag = Vec6::new(0.0, 0.0, model.gravity, 0.0, 0.0, 0.0);
    // Spatial accelerations: d/dt (J v) = J a + J̇ v, accumulated down the tree.
    let mut acc_base = ag;
    for k in 0..6 {
        acc_base += data.s(k) * a[k] + data.ds(k) * data.v[k];
    }
    data.f_base = data.y_base * acc_base + force_cross(&data.ov_base, &(data.y_base * data.ov_base));
    let mut acc = [Vec6::zeros(); N];
    for jx in 0..N {
        let c = 6 + jx;
        let ap = match model.bodies[jx].parent {
            BodyRef::Base => acc_base,
            BodyRef::Link(k) => acc[k],
        };
        acc[jx] = ap + data.s(c) * a[c] + data.ds(c) * data.v[c];
        let y = data.y[jx];
        data.f[jx] = y * acc[jx] + force_cross(&data.ov[jx], &(y * data.ov[jx]));
    }
    for jx in (0..N).rev() {
        let c = 6 + jx;
        out[c] = data.s(c).dot(&data.f[jx]) + model.armature[jx] * a[c];
        let f = data.f[jx];
        match model.bodies[jx].parent {
            BodyRef::Base => data.f_base += f,
            BodyRef::Link(k) => data.f[k] += f,
        }
    }
    for k in 0..6 {
        out[k] = data.s(k).dot(&data.f_base);
    }
}

/// Fills `nle = C v + g` (needs forward_kinematics).
pub fn nonlinear_effects<const N: usize, const NV: usize>(model: &Model<N, NV>, data: &mut Data<N, NV>) {
    let mut out = SVector::<f64, NV>::zeros();
    rnea(model, data, &SVector::zeros(), &mut out);
    data.nle = out;
}
