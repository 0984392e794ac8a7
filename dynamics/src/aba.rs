//! Articulated-body algorithm in the world frame (as Pinocchio's `aba`): forward dynamics
//! in O(n) without forming M. All spatial quantities are world-frame, so nothing is
//! transformed between parent and child; the free-flyer root is solved as a 6×6 system.

use crate::data::Data;
use crate::forward_dynamics::SingularMassMatrix;
use crate::kinematics::forward_kinematics_no_derivatives;
use crate::model::{BodyRef, Model};
use crate::spatial::{ang, force_cross, hat, join, lin, motion_cross, Mat6, Vec6};
use crate::state::State;
use nalgebra::SVector;

/// A world spatial force (force; moment about the world origin) acting on a body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyForce {
    pub body: BodyRef,
    pub f: Vec6,
}

/// `v̇` for generalized actuation `tau = [f_b; μ_b; τ]` and external world forces.
/// Runs forward_kinematics itself.
pub fn aba<const N: usize, const NV: usize>(
    model: &Model<N, NV>,
    data: &mut Data<N, NV>,
    x: &State<N, NV>,
    tau: &SVector<f64, NV>,
    ext: &[BodyForce],
) -> Result<SVector<f64, NV>, SingularMassMatrix> {
    forward_kinematics_no_derivatives(model, data, x);
    aba_after_kinematics(model, data, tau, ext)
}

/// [`aba`] on kinematics already computed (so that external forces can be placed at
/// points of the current configuration first); `dj` is not needed.
pub fn aba_after_kinematics<const N: usize, const NV: usize>(
    model: &Model<N, NV>,
    data: &mut Data<N, NV>,
    tau: &SVector<f64, NV>,
    ext: &[BodyForce],
) -> Result<SVector<f64, NV>, SingularMassMatrix> {
    // bias forces p_i = v_i ×* (Y_i v_i) − f_ext,i ; articulated inertias start as Y_i
    let mut pa_base = force_cross(&data.ov_base, &(data.y_base * data.ov_base));
    let mut ia_base = data.y_base;
    let mut pa = [Vec6::zeros(); N];
    for jx in 0..N {
        pa[jx] = force_cross(&data.ov[jx], &(data.y[jx] * data.ov[jx]));
    }
    // children's articulated contributions, accumulated into the parent's slot of `yc`
    let mut touched = [false; N];
    for e in ext {
        match e.body {
            BodyRef::Base => pa_base -= e.f,
            BodyRef::Link(k) => pa[k] -= e.f,
        }
    }
    let mut u_vec = [Vec6::zeros(); N];
    let mut d_inv = [0.0; N];
    let mut u_sc = [0.0; N];
    let mut c = [Vec6::zeros(); N];
    for jx in (0..N).rev() {
        let col = 6 + jx;
        let s = data.s(col);
        let ia = if touched[jx] { data.y[jx] + data.yc[jx] } else { data.y[jx] };
        let u = ia * s;
        let d = s.dot(&u) + model.armature[jx];
        let di = 1.0 / d;
        let us = tau[col] - s.dot(&pa[jx]);
        c[jx] = motion_cross(&data.ov[jx], &s) * data.v[col];
        let ia_a: Mat6 = ia - u * u.transpose() * di;
        let pa_a = pa[jx] + ia_a * c[jx] + u * (us * di);
        u_vec[jx] = u;
        d_inv[jx] = di;
        u_sc[jx] = us;
        match model.bodies[jx].parent {
            BodyRef::Base => {
                ia_base += ia_a;
                pa_base += pa_a;
            }
            BodyRef::Link(k) => {
                if touched[k] {
                    data.yc[k] += ia_a;
                } else {
                    data.yc[k] = ia_a;
                    touched[k] = true;
                }
                pa[k] += pa_a;
            }
        }
    }
    // root: Ia a' = J_b^{-T} τ_b − p, with a' = a + a_g the gravity-offset acceleration
    let (r, p) = (data.base_r, data.base_p);
    let fb = r * tau.fixed_rows::<3>(0);
    let mb = r * tau.fixed_rows::<3>(3);
    let f_world = join(&fb, &(mb + p.cross(&fb)));
    let chol = ia_base.cholesky().ok_or(SingularMassMatrix)?;
    let a_base = chol.solve(&(f_world - pa_base));
    let ag = Vec6::new(0.0, 0.0, model.gravity, 0.0, 0.0, 0.0);
    let mut out = SVector::<f64, NV>::zeros();
    // v̇_base = J_b^{-1} (a' − a_g)   (J̇_b v_base = v_b × v_b = 0)
    let a_true = a_base - ag;
    let (al, aa) = (lin(&a_true), ang(&a_true));
    let rt = r.transpose();
    let vd_lin = rt * (al - hat(&p) * aa);
    let vd_ang = rt * aa;
    for k in 0..3 {
        out[k] = vd_lin[k];
        out[3 + k] = vd_ang[k];
    }
    let mut acc = [Vec6::zeros(); N];
    for jx in 0..N {
        let ap = match model.bodies[jx].parent {
            BodyRef::Base => a_base,
            BodyRef::Link(k) => acc[k],
        };
        let a_in = ap + c[jx];
        let qdd = (u_sc[jx] - u_vec[jx].dot(&a_in)) * d_inv[jx];
        out[6 + jx] = qdd;
        acc[jx] = a_in + data.s(6 + jx) * qdd;
    }
    Ok(out)
}
