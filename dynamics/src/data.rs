//! The reusable workspace: every buffer an algorithm writes, allocated once.

use crate::model::Model;
use crate::spatial::{Mat3, Mat6, Vec3, Vec6};
use nalgebra::{SMatrix, SVector};

/// Workspace for one [`Model`]. Fields are filled by the algorithms named in their docs;
/// each algorithm documents what it needs to have run first.
#[derive(Clone, Debug)]
pub struct Data<const N: usize, const NV: usize> {
    // --- forward_kinematics ---
    /// The velocity the kinematics were evaluated at.
    pub v: SVector<f64, NV>,
    pub base_r: Mat3,
    pub base_p: Vec3,
    /// Body frames in world (rotation, origin).
    pub r: [Mat3; N],
    pub p: [Vec3; N],
    /// World-frame spatial velocities of the base and of every body.
    pub ov_base: Vec6,
    pub ov: [Vec6; N],
    /// World-frame motion subspace: column `k` is the world spatial motion produced by `v[k] = 1`.
    pub j: SMatrix<f64, 6, NV>,
    /// Its time derivative (`ov_k × S_k` column-wise).
    pub dj: SMatrix<f64, 6, NV>,
    /// World-frame spatial inertias.
    pub y_base: Mat6,
    pub y: [Mat6; N],
    // --- composite inertias (crba, gravity, coriolis); aba reuses `yc` as the scratch of the
    // children's articulated inertias (it runs alone: callers recompute what they need after) ---
    pub yc_base: Mat6,
    pub yc: [Mat6; N],
    // --- coriolis ---
    pub bc_base: Mat6,
    pub bc: [Mat6; N],
    pub(crate) dfdv: SMatrix<f64, 6, NV>,
    // --- rnea ---
    pub(crate) f_base: Vec6,
    pub(crate) f: [Vec6; N],
    // --- outputs ---
    /// Mass matrix (crba), armature included.
    pub m: SMatrix<f64, NV, NV>,
    /// Coriolis matrix with `Ṁ = C + Cᵀ` (coriolis).
    pub c: SMatrix<f64, NV, NV>,
    /// Generalized gravity (gravity).
    pub g: SVector<f64, NV>,
    /// `C v + g` (nonlinear_effects).
    pub nle: SVector<f64, NV>,
    /// Centre of mass, its velocity, Jacobian and Jacobian derivative, world (center_of_mass).
    pub com: Vec3,
    pub com_velocity: Vec3,
    pub jcom: SMatrix<f64, 3, NV>,
    pub djcom: SMatrix<f64, 3, NV>,
    /// End-effector placement and its world-aligned Jacobian `[ṗ_e; ω_e] = J v` and `J̇` (ee_jacobian).
    pub ee_r: Mat3,
    pub ee_p: Vec3,
    pub jee: SMatrix<f64, 6, NV>,
    pub djee: SMatrix<f64, 6, NV>,
}

impl<const N: usize, const NV: usize> Data<N, NV> {
    pub fn new(_model: &Model<N, NV>) -> Self {
        let z3 = Mat3::zeros();
        let z6 = Mat6::zeros();
        Data {
            v: SVector::zeros(),
            base_r: Mat3::identity(),
            base_p: Vec3::zeros(),
            r: [z3; N],
            p: [Vec3::zeros(); N],
            ov_base: Vec6::zeros(),
            ov: [Vec6::zeros(); N],
            j: SMatrix::zeros(),
            dj: SMatrix::zeros(),
            y_base: z6,
            y: [z6; N],
            yc_base: z6,
            yc: [z6; N],
            bc_base: z6,
            bc: [z6; N],
            dfdv: SMatrix::zeros(),
            f_base: Vec6::zeros(),
            f: [Vec6::zeros(); N],
            m: SMatrix::zeros(),
            c: SMatrix::zeros(),
            g: SVector::zeros(),
            nle: SVector::zeros(),
            com: Vec3::zeros(),
            com_velocity: Vec3::zeros(),
            jcom: SMatrix::zeros(),
            djcom: SMatrix::zeros(),
            ee_r: Mat3::identity(),
            ee_p: Vec3::zeros(),
            jee: SMatrix::zeros(),
            djee: SMatrix::zeros(),
        }
    }

    /// Column `k` of the world motion subspace.
    #[inline]
    pub fn s(&self, k: usize) -> Vec6 {
        self.j.fixed_view::<6, 1>(0, k).into_owned()
    }

    #[inline]
    pub fn ds(&self, k: usize) -> Vec6 {
        self.dj.fixed_view::<6, 1>(0, k).into_owned()
    }
}
