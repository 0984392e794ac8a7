//! Composite rigid-body inertias `Yc_j = Σ_{i ∈ subtree(j)} Y_i` (world frame).

use crate::data::Data;
use crate::model::{BodyRef, Model};

/// Fills `yc_base`, `yc` (needs forward_kinematics).
pub fn composite_inertias<const N: usize, const NV: usize>(model: &Model<N, NV>, data: &mut Data<N, NV>) {
    data.yc = data.y;
    data.yc_base = data.y_base;
    for jx in (0..N).rev() {
        let yc = data.yc[jx];
        match model.bodies[jx].parent {
            BodyRef::Base => data.yc_base += yc,
            BodyRef::Link(k) => data.yc[k] += yc,
        }
    }
}
