//! Coriolis matrix with `Ṁ = C + Cᵀ`: the algorithm of Echeandia & Wensing (2021), in the
//! form of Pinocchio's `computeCoriolisMatrix`, so both give the same factorization:
//! `C = Σ_i J_iᵀ (Y_i J̇_i + B_i J_i)`, `B_i = ½ (v_i ×* Y_i − Y_i v_i× + (· ×* Y_i v_i))`.

use crate::data::Data;
use crate::model::{BodyRef, Model};
use crate::spatial::{force_cross_matrix_bar, motion_cross_matrix, Mat6, Vec6};

/// `B = ½ (v×* Y − Y v× + (Y v)×̄*)`; with `v×* = −(v×)ᵀ` and `Y = Yᵀ`, `v×* Y = −(Y v×)ᵀ`,
/// so one product `P = Y (v×)` gives `B = ½ (H̄ − P − Pᵀ)`.
fn b_matrix(y: &Mat6, ov: &Vec6) -> Mat6 {
    let h = y * ov;
    let p = y * motion_cross_matrix(ov);
    (force_cross_matrix_bar(&h) - p - p.transpose()) * 0.5
}

/// Fills `c` (and the composites `yc`, `bc`). Needs forward_kinematics.
pub fn coriolis<const N: usize, const NV: usize>(model: &Model<N, NV>, data: &mut Data<N, NV>) {
    data.yc = data.y;
    data.yc_base = data.y_base;
    data.bc_base = b_matrix(&data.y_base, &data.ov_base);
    for jx in 0..N {
        data.bc[jx] = b_matrix(&data.y[jx], &data.ov[jx]);
    }
    for jx in (0..N).rev() {
        let cj = 6 + jx;
        let (s, ds) = (data.s(cj), data.ds(cj));
        let (yc, bc) = (data.yc[jx], data.bc[jx]);
        let dfdv = yc * ds + bc * s;
        data.dfdv.fixed_view_mut::<6, 1>(0, cj).copy_from(&dfdv);
        // row cj, columns of the subtree of jx (jx itself included)
        for kx in jx..model.subtree_end[jx] {
            data.c[(cj, 6 + kx)] = s.dot(&data.dfdv.fixed_view::<6, 1>(0, 6 + kx));
        }
        // row cj, columns of the ancestors (arm joints, then the six base columns)
        let ag = yc * s;
        let tmp = bc.transpose() * s; // (sᵀ Bc)ᵀ
        let mut b = model.bodies[jx].parent;
        while let BodyRef::Link(k) = b {
            let ck = 6 + k;
            data.c[(cj, ck)] = ag.dot(&data.ds(ck)) + tmp.dot(&data.s(ck));
            b = model.bodies[k].parent;
        }
        for ck in 0..6 {
            data.c[(cj, ck)] = ag.dot(&data.ds(ck)) + tmp.dot(&data.s(ck));
        }
        // non-supporting pairs of a tree
        for kx in 0..jx {
            if !model.support[jx][kx] {
                data.c[(cj, 6 + kx)] = 0.0;
            }
        }
        for kx in model.subtree_end[jx]..N {
            data.c[(cj, 6 + kx)] = 0.0;
        }
        match model.bodies[jx].parent {
            BodyRef::Base => {
                data.yc_base += yc;
                data.bc_base += bc;
            }
            BodyRef::Link(k) => {
                data.yc[k] += yc;
                data.bc[k] += bc;
            }
        }
    }
    // base rows: every column is in the base's subtree
    let jb = data.j.fixed_view::<6, 6>(0, 0).into_owned();
    let djb = data.dj.fixed_view::<6, 6>(0, 0).into_owned();
    let dfdv_b = data.yc_base * djb + data.bc_base * jb;
    data.dfdv.fixed_view_mut::<6, 6>(0, 0).copy_from(&dfdv_b);
    let rows = jb.transpose() * data.dfdv;
    data.c.fixed_view_mut::<6, NV>(0, 0).copy_from(&rows);
}
