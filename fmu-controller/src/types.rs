//! Fixed-size types of the 13-DoF aerial manipulator (n = 7 joints).

use nalgebra::{SMatrix, SVector};

pub const N: usize = 7;
pub const NV: usize = 13;
pub type V3 = SVector<f64, 3>;
pub type V7 = SVector<f64, N>;
pub type V13 = SVector<f64, NV>;
pub type M3 = SMatrix<f64, 3, 3>;
pub type M7 = SMatrix<f64, N, N>;
pub type M13 = SMatrix<f64, NV, NV>;
pub type M3x13 = SMatrix<f64, 3, NV>;
pub type M7x13 = SMatrix<f64, N, NV>;
pub type M13x3 = SMatrix<f64, NV, 3>;
pub type M13x7 = SMatrix<f64, NV, N>;
pub type M7x3 = SMatrix<f64, N, 3>;
pub type M3x7 = SMatrix<f64, 3, N>;
