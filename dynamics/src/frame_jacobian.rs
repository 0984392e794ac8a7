//! Placement, world-aligned Jacobian and its time derivative of a body-fixed frame
//! (Pinocchio's `LOCAL_WORLD_ALIGNED`): rows `[ṗ_f; ω_f]`, `ṗ_f` the point velocity.

use crate::data::Data;
use crate::kinematics::{body_placement, body_velocity, for_each_support_col};
use crate::model::Model;
use crate::spatial::{ang, lin, join, Mat3, Vec3};
use nalgebra::SMatrix;

/// World placement, `J` and `J̇` of frame `frame` (needs forward_kinematics).
pub fn frame_jacobian<const N: usize, const NV: usize>(
    model: &Model<N, NV>,
    data: &Data<N, NV>,
    frame: usize,
    jac: &mut SMatrix<f64, 6, NV>,
    djac: &mut SMatrix<f64, 6, NV>,
) -> (Mat3, Vec3) {
    let f = &model.frames[frame];
    let (rk, pk) = body_placement(data, f.body);
    let (r, p) = (rk * f.r, pk + rk * f.p);
    let ov = body_velocity(data, f.body);
    let pd: Vec3 = lin(&ov) + ang(&ov).cross(&p);
    jac.fill(0.0);
    djac.fill(0.0);
    for_each_support_col(model, f.body, |k| {
        let (s, ds) = (data.s(k), data.ds(k));
        let (sl, sa, dsl, dsa) = (lin(&s), ang(&s), lin(&ds), ang(&ds));
        jac.fixed_view_mut::<6, 1>(0, k).copy_from(&join(&(sl - p.cross(&sa)), &sa));
        djac.fixed_view_mut::<6, 1>(0, k)
            .copy_from(&join(&(dsl - p.cross(&dsa) - pd.cross(&sa)), &dsa));
    });
    (r, p)
}

/// Fills `ee_r`, `ee_p`, `jee`, `djee` for the model's end-effector frame.
pub fn ee_jacobian<const N: usize, const NV: usize>(model: &Model<N, NV>, data: &mut Data<N, NV>) {
    let (mut j, mut dj) = (data.jee, data.djee);
    let (r, p) = frame_jacobian(model, data, model.ee, &mut j, &mut dj);
    data.jee = j;
    data.djee = dj;
    data.ee_r = r;
    data.ee_p = p;
}
