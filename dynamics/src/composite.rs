//! Composite rigid-body inertias `Yc_j = Σ_{i ∈ subtree(j)} Y_i` (world frame).

use crate::data::Data;
use crate::model::{BodyRef, Model};

/// Fills `yc_base`, `yc` (needs forward_kinematics).
pub fn composite_inertias<const N: usize, const NV: usize>(model: &Model<N, NV>, data: &mut Data<N, NV>) {
    data.yc = data.y;
    data.yc_base = data.y_base;
    for jx in (0..N).rev() {
        // topological order: the parent k < jx
        let (lo, hi) = data.yc.split_at_mut(jx);
        match model.bodies[jx].parent {
            BodyRef::Base => data.yc_base += &hi[0],
            BodyRef::Link(k) => lo[k] += &hi[0],
        }
    }
}
