//! Centre of mass: `x_g`, `ẋ_g`, `J_g` and `J̇_g` (world), and the body-frame quantities of
//! control-law.md: `r_g`, `J_rg = ∂r_g/∂q`, `J̇_rg`.

use crate::data::Data;
use crate::model::{BodyRef, Model};
use crate::spatial::{ang, lin, Mat3, Vec3};
use nalgebra::SMatrix;

/// Subtree masses, first moments `h = Σ m_i c_i` and their rates, per joint, and the
/// whole robot's first moment and rate (needs forward_kinematics; `dj` is not used).
#[inline(always)]
fn first_moments<const N: usize, const NV: usize>(
    model: &Model<N, NV>,
    data: &Data<N, NV>,
) -> ([f64; N], [Vec3; N], [Vec3; N], Vec3, Vec3) {
    let mut ms = [0.0; N];
    let mut hs = [Vec3::zeros(); N];
    let mut hds = [Vec3::zeros(); N];
    for (jx, b) in model.bodies.iter().enumerate() {
        let c = data.p[jx] + data.r[jx] * b.inertial.com;
        let ov = data.ov[jx];
        let cd = lin(&ov) + ang(&ov).cross(&c);
        ms[jx] = b.inertial.mass;
        hs[jx] = c * b.inertial.mass;
        hds[jx] = cd * b.inertial.mass;
    }
    let cb = data.base_p + data.base_r * model.base.com;
    let ovb = data.ov_base;
    let mut hb = cb * model.base.mass;
    let mut hdb = (lin(&ovb) + ang(&ovb).cross(&cb)) * model.base.mass;
    for jx in (0..N).rev() {
        match model.bodies[jx].parent {
            BodyRef::Base => {
                hb += hs[jx];
                hdb += hds[jx];
            }
            BodyRef::Link(k) => {
                ms[k] += ms[jx];
                let (h, hd) = (hs[jx], hds[jx]);
                hs[k] += h;
                hds[k] += hd;
            }
        }
    }
    (ms, hs, hds, hb, hdb)
}

/// Fills `com` and `com_velocity` only (needs forward_kinematics, with or without
/// derivatives): what a plant reports, without the Jacobians of [`center_of_mass`].
pub fn center_of_mass_position_velocity<const N: usize, const NV: usize>(model: &Model<N, NV>, data: &mut Data<N, NV>) {
    let (_, _, _, hb, hdb) = first_moments(model, data);
    data.com = hb / model.total_mass;
    data.com_velocity = hdb / model.total_mass;
}

/// Fills `com`, `com_velocity`, `jcom`, `djcom` (needs forward_kinematics).
///
/// Column `k` of `J_g` is `(m_k S_k,lin − h_k × S_k,ang)/m` with `m_k`, `h_k = Σ m_i c_i` the
/// mass and first moment of the subtree moved by `k`; `J̇_g` differentiates that exactly.
pub fn center_of_mass<const N: usize, const NV: usize>(model: &Model<N, NV>, data: &mut Data<N, NV>) {
    let m = model.total_mass;
    let (ms, hs, hds, hb, hdb) = first_moments(model, data);
    data.com = hb / m;
    data.com_velocity = hdb / m;
    let mut col = |k: usize, mk: f64, h: &Vec3, hd: &Vec3| {
        let (s, ds) = (data.s(k), data.ds(k));
        let jc = (lin(&s) * mk - h.cross(&ang(&s))) / m;
        let djc = (lin(&ds) * mk - hd.cross(&ang(&s)) - h.cross(&ang(&ds))) / m;
        data.jcom.fixed_view_mut::<3, 1>(0, k).copy_from(&jc);
        data.djcom.fixed_view_mut::<3, 1>(0, k).copy_from(&djc);
    };
    for k in 0..6 {
        col(k, m, &hb, &hdb);
    }
    for jx in 0..N {
        col(6 + jx, ms[jx], &hs[jx], &hds[jx]);
    }
}

/// Body-frame CoM quantities of control-law.md (after center_of_mass).
#[derive(Clone, Copy, Debug)]
pub struct ComBody<const N: usize> {
    /// `r_g = R_bᵀ (x_g − p_b)`.
    pub r_g: Vec3,
    /// `J_rg = ∂r_g/∂q` (3×n).
    pub j_rg: SMatrix<f64, 3, N>,
    /// `J̇_rg = R_bᵀ J̇_g,q − hat(ω_b) J_rg`.
    pub dj_rg: SMatrix<f64, 3, N>,
}

/// `r_g`, `J_rg`, `J̇_rg` from `J_g = R_b [I, −hat(r_g), J_rg]`.
pub fn com_body<const N: usize, const NV: usize>(data: &Data<N, NV>) -> ComBody<N> {
    let rt: Mat3 = data.base_r.transpose();
    let r_g = rt * (data.com - data.base_p);
    let j_rg = rt * data.jcom.fixed_view::<3, N>(0, 6);
    let w = Vec3::new(data.v[3], data.v[4], data.v[5]);
    let dj_rg = rt * data.djcom.fixed_view::<3, N>(0, 6) - crate::spatial::hat(&w) * j_rg;
    ComBody { r_g, j_rg, dj_rg }
}
