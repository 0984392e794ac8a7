//! End-effector pose + q3 task control, eqs (17)–(20): the task error `ỹ` and its velocity
//! error `z̃` (18), the desired task velocity `z_d` (19), and the task-space law (20)
//! `u3 = J3ᵀ(Λ_z ż_d + Γ_z z_d − K_z z̃)` with `J3⁻¹` (Assumption 1: a damped inverse when
//! ill-conditioned).

use crate::decoupling::ClosedFormDecoupling;
use crate::orientation::{orientation_error, OrientationError};
use crate::task::{TaskJacobian, Q3};
use crate::types::*;
use dynamics::{AerialManipulatorData, AerialManipulatorState};
use trajectory::RefSample;

/// Task gains (Table II).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TaskGains {
    pub ky: V7,
    pub kz: M7,
}

impl Default for TaskGains {
    fn default() -> Self {
        TaskGains { ky: V7::from_column_slice(&[30.0, 30.0, 30.0, 10.0, 10.0, 10.0, 7.0]), kz: M7::identity() * 30.0 }
    }
}

/// What (17)–(20) take from the state, the decoupling and the other two loops.
pub struct TaskInputs<'a> {
    /// Dynamics quantities at `x` (EE pose and Jacobians, `C`, `M`, CoM velocity).
    pub data: &'a AerialManipulatorData,
    pub decoupling: &'a ClosedFormDecoupling,
    pub x: &'a AerialManipulatorState,
    pub reference: &'a RefSample,
    /// The CoM acceleration the CoM loop (10)–(13) commands.
    pub a_g: &'a V3,
    /// The base angular acceleration the attitude loop (16) commands.
    pub w_b_dot_cmd: &'a V3,
    /// `S2 ω_b`, `C S2 ω_b`, `Cᵀ S2 ω_b` (shared with the attitude loop and the assembly).
    pub x2: &'a V13,
    pub c_x2: &'a V13,
    pub ct_x2: &'a V13,
}

/// What (17)–(20) produce.
#[derive(Clone, Debug)]
pub struct TaskOut {
    /// (20) `u3`.
    pub u3: V7,
    /// `J3` and its 1-norm condition number; `singular` when above `guard.condMax`.
    pub j3: M7,
    pub cond_j3: f64,
    pub singular: bool,
    pub orientation: OrientationError,
    /// (17) `ỹ = [p_e − p_ed; e_o; q3 − q3d]` and its rate.
    pub y_err: V7,
    pub y_err_dot: V7,
    /// (18) `z̃ = z − z_d`, (19) `z_d`, and `ż_d`.
    pub z_err: V7,
    pub z_d: V7,
    pub z_d_dot: V7,
    /// `ρ`, the velocity the task Jacobian `J3` maps to `z = J3 ρ`.
    pub rho: V7,
}

/// (17)–(20) with products of `J1, J2, J̇` with vectors only (`J3` as a matrix).
pub fn task_control(gains: &TaskGains, cond_max: f64, i: &TaskInputs) -> TaskOut {
    let (data, d, x, r) = (i.data, i.decoupling, i.x, i.reference);
    let (r_b, w_b) = (x.r, x.omega_b());
    let tj = TaskJacobian { jee: &data.jee, djee: &data.djee };
    // J3 = J_task Zᵀ as a matrix; J1, J2, J̇ only through their products with vectors
    // (S1 = [R_bᵀ; 0; 0], Ṡ1 = [−hat(ω_b) R_bᵀ; 0; 0], S3 = Zᵀ, Ṡ3 = Żᵀ)
    let j3 = tj.times_zt(&d.j_rg);
    let rbt = r_b.transpose();
    let j1_times = |a: &V3| tj.times_linear(&(rbt * a));
    let dj1_times = |a: &V3| {
        let b = rbt * a;
        tj.dot_times_linear(&b) - tj.times_linear(&w_b.cross(&b))
    };
    let j2_times = |a: &V3| tj.times(&(d.s2 * a));
    // J̇2 ω_b = J̇_task S2 ω_b + J_task Ṡ2 ω_b, Ṡ2 ω_b = M⁻¹J_bωᵀ Λ̇22 ω_b − M⁻¹ Ṁ S2 ω_b
    let mdot_x2 = i.c_x2 + i.ct_x2;
    let s2dot_w = d.s2dot_times(&mdot_x2);
    let dj2_w = tj.dot_times(i.x2) + tj.times(&s2dot_w);
    let ydot = tj.times(&x.v); // [ṗ_e; ω_e; q̇3]
    let ori = orientation_error(&data.ee_r, &r.r_ed, &ydot.fixed_rows::<3>(3).into_owned(), &r.w_ed);
    // (17)
    let mut y_err = V7::zeros();
    y_err.fixed_rows_mut::<3>(0).copy_from(&(data.ee_p - r.x_ed[0]));
    y_err.fixed_rows_mut::<3>(3).copy_from(&ori.e);
    y_err[6] = x.q[2] - r.q3[0];
    let mut yd_dot = V7::zeros();
    yd_dot.fixed_rows_mut::<3>(0).copy_from(&r.x_ed[1]);
    yd_dot.fixed_rows_mut::<3>(3).copy_from(&r.w_ed);
    yd_dot[6] = r.q3[1];
    let mut yd_ddot = V7::zeros();
    yd_ddot.fixed_rows_mut::<3>(0).copy_from(&r.x_ed[2]);
    yd_ddot.fixed_rows_mut::<3>(3).copy_from(&r.dw_ed);
    yd_ddot[6] = r.q3[2];
    let mut y_err_dot = V7::zeros();
    y_err_dot.fixed_rows_mut::<3>(0).copy_from(&(ydot.fixed_rows::<3>(0) - r.x_ed[1]));
    y_err_dot.fixed_rows_mut::<3>(3).copy_from(&ori.e_dot);
    y_err_dot[6] = x.v[Q3] - r.q3[1];
    // (18), (19)
    let ky = &gains.ky;
    let rho = d.rho(&x.v);
    let z = j3 * rho;
    let v_g = data.com_velocity;
    let z_d = yd_dot - j1_times(&v_g) - tj.times(i.x2) - ky.component_mul(&y_err);
    let z_err = z - z_d;
    let z_d_dot = yd_ddot - j1_times(i.a_g) - dj1_times(&v_g) - j2_times(i.w_b_dot_cmd) - dj2_w - ky.component_mul(&y_err_dot);
    // J3⁻¹ (Assumption 1): LU inverse, its 1-norm condition number; a damped inverse
    // when ill-conditioned (or singular)
    let inv = j3.lu().try_inverse();
    let norm1 = |m: &M7| (0..7).map(|j| m.column(j).abs().sum()).fold(0.0, f64::max);
    let cond_j3 = inv.as_ref().map_or(f64::INFINITY, |i| norm1(&j3) * norm1(i));
    let singular = !(cond_j3 <= cond_max);
    let j3inv = match inv {
        Some(i) if !singular => i,
        _ => {
            let lam2 = (norm1(&j3) / cond_max).powi(2);
            (j3.transpose() * j3 + M7::identity() * lam2).try_inverse().unwrap_or_else(M7::zeros) * j3.transpose()
        }
    };
    // (20) u3 = J3ᵀ(Λ_z ż_d + Γ_z z_d − K_z z̃) = Λ33 J3⁻¹ ż_d + (Γ33 − Λ33 J3⁻¹ J̇3) J3⁻¹ z_d − J3ᵀ K_z z̃
    let w1 = j3inv * z_d;
    // J̇3 w1 = J̇_task Zᵀ w1 + J_task Żᵀ w1 ; Γ33 w1 = Z C Zᵀ w1 + Z M Żᵀ w1
    let (zt_w1, zdt_w1) = (d.zt_times(&w1), d.zdot_t_times(&w1));
    let dj3_w1 = tj.dot_times(&zt_w1) + tj.times(&zdt_w1);
    let gamma33_w1 = d.z_times(&(data.c * zt_w1 + data.m * zdt_w1));
    let u3 = d.lambda33 * (j3inv * z_d_dot - j3inv * dj3_w1) + gamma33_w1 - j3.transpose() * (gains.kz * z_err);
    TaskOut { u3, j3, cond_j3, singular, orientation: ori, y_err, y_err_dot, z_err, z_d, z_d_dot, rho }
}
