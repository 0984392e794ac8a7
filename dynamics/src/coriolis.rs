//! Coriolis matrix with `Ṁ = C + Cᵀ`: the algorithm of Echeandia & Wensing (2021), in the
//! form of Pinocchio's `computeCoriolisMatrix`, so both give the same factorization:
//! `C = Σ_i J_iᵀ (Y_i J̇_i + B_i J_i)`, `B_i = ½ (v_i ×* Y_i − Y_i v_i× + (· ×* Y_i v_i))`.

use crate::data::Data;
use crate::model::{BodyRef, Model};
use crate::spatial::{ang, hat, lin, Mat3, Mat6, Vec6};

/// `B = ½ (v×* Y − Y v× + (Y v)×̄*)`; with `v×* = −(v×)ᵀ` and `Y = Yᵀ`, `v×* Y = −(Y v×)ᵀ`,
/// so one product `P = Y (v×)` gives `B = ½ (H̄ − P − Pᵀ)`. `P` is formed by 3×3 blocks:
/// with `v× = [[ŵ, û], [0, ŵ]]`, `P = [[Y11 ŵ, Y11 û + Y12 ŵ], [Y21 ŵ, Y21 û + Y22 ŵ]]`.
///
/// `Y` is one body's spatial inertia (spatial::spatial_inertia), so `Y11 = m I`: then
/// `P11 = m ŵ` is skew and the top-left block of `B` is zero, and `Y11 û = m û`.
fn b_matrix_into(y: &Mat6, ov: &Vec6, b: &mut Mat6) {
    let m = y[(0, 0)];
    debug_assert!(y.fixed_view::<3, 3>(0, 0) == Mat3::identity() * m, "not a single body's spatial inertia");
    let h = y * ov;
    let (wh, uh) = (hat(&ang(ov)), hat(&lin(ov)));
    let (hl, ha) = (hat(&lin(&h)), hat(&ang(&h)));
    let y12 = y.fixed_view::<3, 3>(0, 3).into_owned();
    let y21 = y.fixed_view::<3, 3>(3, 0).into_owned();
    let y22 = y.fixed_view::<3, 3>(3, 3).into_owned();
    let p12: Mat3 = uh * m + y12 * wh;
    let p21: Mat3 = y21 * wh;
    let p22: Mat3 = y21 * uh + y22 * wh;
    b.fixed_view_mut::<3, 3>(0, 0).fill(0.0);
    b.fixed_view_mut::<3, 3>(0, 3).copy_from(&((hl + p12 + p21.transpose()) * -0.5));
    b.fixed_view_mut::<3, 3>(3, 0).copy_from(&((hl + p21 + p12.transpose()) * -0.5));
    b.fixed_view_mut::<3, 3>(3, 3).copy_from(&((ha + p22 + p22.transpose()) * -0.5));
}

/// Fills `c` (and the composites `yc`, `bc`). Needs forward_kinematics.
pub fn coriolis<const N: usize, const NV: usize>(model: &Model<N, NV>, data: &mut Data<N, NV>) {
    data.yc = data.y;
    data.yc_base = data.y_base;
    b_matrix_into(&data.y_base, &data.ov_base, &mut data.bc_base);
    for jx in 0..N {
        b_matrix_into(&data.y[jx], &data.ov[jx], &mut data.bc[jx]);
    }
    for jx in (0..N).rev() {
        let cj = 6 + jx;
        let (s, ds) = (data.s(cj), data.ds(cj));
        // bodies are in topological order: the parent k < jx, so split there
        let (yc_lo, yc_hi) = data.yc.split_at_mut(jx);
        let (bc_lo, bc_hi) = data.bc.split_at_mut(jx);
        let (yc, bc) = (&yc_hi[0], &bc_hi[0]);
        let dfdv = yc * ds + bc * s;
        data.dfdv.fixed_view_mut::<6, 1>(0, cj).copy_from(&dfdv);
        // row cj, columns of the subtree of jx (jx itself included)
        for kx in jx..model.subtree_end[jx] {
            data.c[(cj, 6 + kx)] = s.dot(&data.dfdv.fixed_view::<6, 1>(0, 6 + kx));
        }
        // row cj, columns of the ancestors (arm joints, then the six base columns)
        let ag = yc * s;
        let tmp = bc.tr_mul(&s); // (sᵀ Bc)ᵀ
        let col = |k: usize| ag.dot(&data.dj.fixed_view::<6, 1>(0, k)) + tmp.dot(&data.j.fixed_view::<6, 1>(0, k));
        let mut b = model.bodies[jx].parent;
        while let BodyRef::Link(k) = b {
            data.c[(cj, 6 + k)] = col(6 + k);
            b = model.bodies[k].parent;
        }
        for ck in 0..6 {
            data.c[(cj, ck)] = col(ck);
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
                yc_lo[k] += yc;
                bc_lo[k] += bc;
            }
        }
    }
    // base rows: every column is in the base's subtree
    let jb = data.j.fixed_view::<6, 6>(0, 0);
    let djb = data.dj.fixed_view::<6, 6>(0, 0);
    let dfdv_b = data.yc_base * djb + data.bc_base * jb;
    data.dfdv.fixed_view_mut::<6, 6>(0, 0).copy_from(&dfdv_b);
    jb.tr_mul_to(&data.dfdv, &mut data.c.fixed_view_mut::<6, NV>(0, 0));
}
