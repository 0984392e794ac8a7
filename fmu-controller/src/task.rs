//! The task Jacobian of (17): `y = [p_e; φ_e; q3]`, rows `J_task = [J_ee; e_q3ᵀ]` (`J_ee`
//! world-aligned, 6×13) and `J̇_task = [J̇_ee; 0]`, applied to vectors without forming the
//! 7×13 matrices.

use crate::types::*;
use nalgebra::SMatrix;

/// Index of `q3` in `v`.
pub const Q3: usize = 6 + 2;

/// `J_task` and `J̇_task` over the end-effector Jacobians in the dynamics workspace.
#[derive(Clone, Copy)]
pub struct TaskJacobian<'a> {
    pub jee: &'a SMatrix<f64, 6, NV>,
    pub djee: &'a SMatrix<f64, 6, NV>,
}

impl TaskJacobian<'_> {
    /// `J_task x`.
    pub fn times(&self, x: &V13) -> V7 {
        let mut out = V7::zeros();
        out.fixed_rows_mut::<6>(0).copy_from(&(self.jee * x));
        out[6] = x[Q3];
        out
    }
    /// `J̇_task x`.
    pub fn dot_times(&self, x: &V13) -> V7 {
        let mut out = V7::zeros();
        out.fixed_rows_mut::<6>(0).copy_from(&(self.djee * x));
        out
    }
    /// `J_task [a; 0; 0]` for a base-linear-velocity vector `a`.
    pub fn times_linear(&self, a: &V3) -> V7 {
        let mut out = V7::zeros();
        out.fixed_rows_mut::<6>(0).copy_from(&(self.jee.fixed_view::<6, 3>(0, 0) * a));
        out
    }
    /// `J̇_task [a; 0; 0]`.
    pub fn dot_times_linear(&self, a: &V3) -> V7 {
        let mut out = V7::zeros();
        out.fixed_rows_mut::<6>(0).copy_from(&(self.djee.fixed_view::<6, 3>(0, 0) * a));
        out
    }
    /// `J3 = J_task Zᵀ` with `Zᵀ = [−J_rg; 0; I]`: `[J_ee,q − J_ee,v J_rg; e_3ᵀ]`.
    pub fn times_zt(&self, j_rg: &M3x7) -> M7 {
        let mut j3 = M7::zeros();
        j3.fixed_view_mut::<6, 7>(0, 0).copy_from(&(self.jee.fixed_view::<6, 7>(0, 6) - self.jee.fixed_view::<6, 3>(0, 0) * j_rg));
        j3[(6, Q3 - 6)] = 1.0;
        j3
    }
    /// `J_task` as a 7×13 matrix (diagnostics and tests).
    pub fn dense(&self) -> M7x13 {
        let mut j = M7x13::zeros();
        j.fixed_view_mut::<6, 13>(0, 0).copy_from(self.jee);
        j[(6, Q3)] = 1.0;
        j
    }
    /// `J̇_task` as a 7×13 matrix.
    pub fn dot_dense(&self) -> M7x13 {
        let mut j = M7x13::zeros();
        j.fixed_view_mut::<6, 13>(0, 0).copy_from(self.djee);
        j
    }
}
