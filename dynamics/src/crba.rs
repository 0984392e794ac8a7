//! Mass matrix by the composite rigid-body algorithm (world frame, as Pinocchio's `crba`).

use crate::composite::composite_inertias;
use crate::data::Data;
use crate::model::{BodyRef, Model};

/// Fills `m` (and the composites). Needs forward_kinematics. Armature is added to the
/// joint diagonal.
pub fn crba<const N: usize, const NV: usize>(model: &Model<N, NV>, data: &mut Data<N, NV>) {
    composite_inertias(model, data);
    for jx in (0..N).rev() {
        let cj = 6 + jx;
        let f = data.yc[jx] * data.s(cj);
        data.m[(cj, cj)] = data.s(cj).dot(&f) + model.armature[jx];
        let mut b = model.bodies[jx].parent;
        while let BodyRef::Link(k) = b {
            let v = data.s(6 + k).dot(&f);
            data.m[(6 + k, cj)] = v;
            data.m[(cj, 6 + k)] = v;
            b = model.bodies[k].parent;
        }
        for k in 0..6 {
            let v = data.s(k).dot(&f);
            data.m[(k, cj)] = v;
            data.m[(cj, k)] = v;
        }
        // zero the entries of non-supporting pairs (a tree)
        for k in 0..jx {
            if !model.support[jx][k] {
                data.m[(6 + k, cj)] = 0.0;
                data.m[(cj, 6 + k)] = 0.0;
            }
        }
    }
    let jb = data.j.fixed_view::<6, 6>(0, 0).into_owned();
    let mb = jb.transpose() * data.yc_base * jb;
    for a in 0..6 {
        for b in a..6 {
            // exactly symmetric
            data.m[(a, b)] = mb[(a, b)];
            data.m[(b, a)] = mb[(a, b)];
        }
    }
}
