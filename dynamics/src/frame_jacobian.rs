//! Placement, world-aligned Jacobian and its time derivative of a body-fixed frame
//! (Pinocchio's `LOCAL_WORLD_ALIGNED`): rows `[ṗ_f; ω_f]`, `ṗ_f` the point velocity.

use crate::data::Data;
use crate::kinematics::{body_placement, body_velocity, for_each_support_col};
use crate::model::Model;
use crate::spatial::{ang, lin, Mat3, Vec3};
use nalgebra::SMatrix;

/// World placement, `J` and `J̇` of frame `frame` (needs forward_kinematics).
pub fn frame_jacobian<const N: usize, const NV: usize>(
    model: &Model<N, NV>,
    data: &Data<N, NV>,
    frame: usize,
    jac: &mut SMatrix<f64, 6, NV>,
    djac: &mut SMatrix<f64, 6, NV>,
) -> (Mat3, Vec3) {
    let (r, p, pd) = frame_motion(model, data, frame);
    fill_jacobians(model, &data.j, &data.dj, model.frames[frame].body, &p, &pd, jac, djac);
    (r, p)
}

/// Placement `(R, p)` and point velocity `ṗ` of frame `frame`.
fn frame_motion<const N: usize, const NV: usize>(model: &Model<N, NV>, data: &Data<N, NV>, frame: usize) -> (Mat3, Vec3, Vec3) {
    let f = &model.frames[frame];
    let (rk, pk) = body_placement(data, f.body);
    let (r, p) = (rk * f.r, pk + rk * f.p);
    let ov = body_velocity(data, f.body);
    let pd: Vec3 = lin(&ov) + ang(&ov).cross(&p);
    (r, p, pd)
}

/// Columns `[S_lin − p × S_ang; S_ang]` and their rates, for the joints supporting `body`.
#[allow(clippy::too_many_arguments)] // the Jacobian's inputs are the equation's symbols; a struct would only rename them
fn fill_jacobians<const N: usize, const NV: usize>(
    model: &Model<N, NV>,
    j: &SMatrix<f64, 6, NV>,
    dj: &SMatrix<f64, 6, NV>,
    body: crate::model::BodyRef,
    p: &Vec3,
    pd: &Vec3,
    jac: &mut SMatrix<f64, 6, NV>,
    djac: &mut SMatrix<f64, 6, NV>,
) {
    jac.fill(0.0);
    djac.fill(0.0);
    for_each_support_col(model, body, |k| {
        let (s, ds) = (j.fixed_view::<6, 1>(0, k), dj.fixed_view::<6, 1>(0, k));
        let (sl, sa) = (s.fixed_rows::<3>(0), s.fixed_rows::<3>(3));
        let (dsl, dsa) = (ds.fixed_rows::<3>(0), ds.fixed_rows::<3>(3));
        jac.fixed_view_mut::<3, 1>(0, k).copy_from(&(sl - p.cross(&sa)));
        jac.fixed_view_mut::<3, 1>(3, k).copy_from(&sa);
        djac.fixed_view_mut::<3, 1>(0, k).copy_from(&(dsl - p.cross(&dsa) - pd.cross(&sa)));
        djac.fixed_view_mut::<3, 1>(3, k).copy_from(&dsa);
    });
}

/// Fills `ee_r`, `ee_p`, `jee`, `djee` for the model's end-effector frame.
pub fn ee_jacobian<const N: usize, const NV: usize>(model: &Model<N, NV>, data: &mut Data<N, NV>) {
    let (r, p, pd) = frame_motion(model, data, model.ee);
    fill_jacobians(model, &data.j, &data.dj, model.frames[model.ee].body, &p, &pd, &mut data.jee, &mut data.djee);
    data.ee_r = r;
    data.ee_p = p;
}
