//! Generalized gravity `g(x) = J_gᵀ m g e3` (as Pinocchio's `computeGeneralizedGravity`).

use crate::composite::composite_inertias;
use crate::data::Data;
use crate::model::Model;
use crate::spatial::Vec6;

/// Fills `g` (and the composites). Needs forward_kinematics.
pub fn gravity<const N: usize, const NV: usize>(model: &Model<N, NV>, data: &mut Data<N, NV>) {
    composite_inertias(model, data);
    // Y (g e3, 0) is minus the world gravity wrench of the subtree.
    let ag = Vec6::new(0.0, 0.0, model.gravity, 0.0, 0.0, 0.0);
    let fb = data.yc_base * ag;
    for k in 0..6 {
        data.g[k] = data.s(k).dot(&fb);
    }
    for jx in 0..N {
        data.g[6 + jx] = data.s(6 + jx).dot(&(data.yc[jx] * ag));
    }
}
