//! Forward kinematics: body placements, world spatial velocities, the world motion
//! subspace `J` and its time derivative, and world spatial inertias.

use crate::data::Data;
use crate::model::{BodyRef, JointKind, Model};
use crate::spatial::{hat, join, motion_cross, spatial_inertia, Mat3, Vec3, Vec6};
use crate::state::State;

/// Fills `base_r`, `base_p`, `r`, `p`, `ov_base`, `ov`, `j`, `dj`, `y_base`, `y`.
pub fn forward_kinematics<const N: usize, const NV: usize>(model: &Model<N, NV>, data: &mut Data<N, NV>, x: &State<N, NV>) {
    kinematics(model, data, x, true)
}

/// [`forward_kinematics`] without `dj` (what the articulated-body algorithm needs).
pub fn forward_kinematics_no_derivatives<const N: usize, const NV: usize>(model: &Model<N, NV>, data: &mut Data<N, NV>, x: &State<N, NV>) {
    kinematics(model, data, x, false)
}

#[inline(always)]
fn kinematics<const N: usize, const NV: usize>(model: &Model<N, NV>, data: &mut Data<N, NV>, x: &State<N, NV>, derivatives: bool) {
    let (rb, pb) = (x.r, x.p);
    data.v = x.v;
    data.base_r = rb;
    data.base_p = pb;
    // Free flyer: body twist [v_b; ω_b] → world motion at the origin:
    // ω = R ω_b, v_o = R v_b + p_b × R ω_b, so J_base = [[R, hat(p_b) R], [0, R]].
    let ph_r = hat(&pb) * rb;
    for c in 0..3 {
        let rc = rb.column(c).into_owned();
        data.j.fixed_view_mut::<6, 1>(0, c).copy_from(&join(&rc, &Vec3::zeros()));
        data.j.fixed_view_mut::<6, 1>(0, 3 + c).copy_from(&join(&ph_r.column(c).into_owned(), &rc));
    }
    let mut ov = Vec6::zeros();
    for k in 0..6 {
        ov += data.s(k) * x.v[k];
    }
    data.ov_base = ov;
    if derivatives {
        for k in 0..6 {
            let d = motion_cross(&ov, &data.s(k));
            data.dj.fixed_view_mut::<6, 1>(0, k).copy_from(&d);
        }
    }
    let bi = &model.base;
    data.y_base = spatial_inertia(bi.mass, &(pb + rb * bi.com), &(rb * bi.inertia * rb.transpose()));

    for (jx, body) in model.bodies.iter().enumerate() {
        let (rp, pp, ovp) = match body.parent {
            BodyRef::Base => (rb, pb, data.ov_base),
            BodyRef::Link(k) => (data.r[k], data.p[k], data.ov[k]),
        };
        let rj0: Mat3 = if body.placement_identity { rp } else { rp * body.placement_r };
        let pj0 = pp + rp * body.placement_p;
        let a = rj0 * body.axis; // world axis (invariant under the joint's own motion)
        let qj = x.q[jx];
        let (rj, pj, s) = match body.kind {
            JointKind::Revolute => {
                let (sn, cs) = qj.sin_cos();
                let rj = match body.aligned {
                    // R · rot(±e_k, q): only the two other columns mix
                    Some((k, sign)) => {
                        let (i, j) = ((k + 1) % 3, (k + 2) % 3);
                        let sn = sn * sign;
                        let (ci, cj) = (rj0.column(i).into_owned(), rj0.column(j).into_owned());
                        let mut r = rj0;
                        r.set_column(i, &(ci * cs + cj * sn));
                        r.set_column(j, &(cj * cs - ci * sn));
                        r
                    }
                    None => rj0 * (Mat3::identity() + body.axis_hat * sn + body.axis_hat2 * (1.0 - cs)),
                };
                (rj, pj0, join(&pj0.cross(&a), &a))
            }
            JointKind::Prismatic => (rj0, pj0 + a * qj, join(&a, &Vec3::zeros())),
        };
        let ovj = ovp + s * x.v[6 + jx];
        data.r[jx] = rj;
        data.p[jx] = pj;
        data.ov[jx] = ovj;
        data.j.fixed_view_mut::<6, 1>(0, 6 + jx).copy_from(&s);
        if derivatives {
            data.dj.fixed_view_mut::<6, 1>(0, 6 + jx).copy_from(&motion_cross(&ovj, &s));
        }
        let bi = &body.inertial;
        data.y[jx] = spatial_inertia(bi.mass, &(pj + rj * bi.com), &(rj * bi.inertia * rj.transpose()));
    }
}

/// World placement `(R, p)` of a frame fixed to `body` at `(fr, fp)` (after forward_kinematics).
#[inline]
pub fn body_placement<const N: usize, const NV: usize>(data: &Data<N, NV>, body: BodyRef) -> (Mat3, Vec3) {
    match body {
        BodyRef::Base => (data.base_r, data.base_p),
        BodyRef::Link(k) => (data.r[k], data.p[k]),
    }
}

/// World spatial velocity of a body (after forward_kinematics).
#[inline]
pub fn body_velocity<const N: usize, const NV: usize>(data: &Data<N, NV>, body: BodyRef) -> Vec6 {
    match body {
        BodyRef::Base => data.ov_base,
        BodyRef::Link(k) => data.ov[k],
    }
}

/// Calls `f(col)` for every velocity index that moves `body`: the six base columns, then
/// the joints supporting it.
#[inline]
pub fn for_each_support_col<const N: usize, const NV: usize>(model: &Model<N, NV>, body: BodyRef, mut f: impl FnMut(usize)) {
    for k in 0..6 {
        f(k);
    }
    for jx in 0..N {
        if model.supports(body, jx) {
            f(6 + jx);
        }
    }
}
