//! The configuration and velocity of the floating-base system.

use crate::spatial::{Mat3, Vec3};
use nalgebra::SVector;

/// `x = (p_b, R_b, q)` and `v = [v_b; ω_b; q̇]` with `v_b`, `ω_b` in the **body** frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State<const N: usize, const NV: usize> {
    /// Base origin in world, m.
    pub p: Vec3,
    /// Base rotation, body → world.
    pub r: Mat3,
    /// Joint positions.
    pub q: SVector<f64, N>,
    /// Generalized velocity `[v_b; ω_b; q̇]`.
    pub v: SVector<f64, NV>,
}

impl<const N: usize, const NV: usize> State<N, NV> {
    pub fn zero() -> Self {
        State { p: Vec3::zeros(), r: Mat3::identity(), q: SVector::zeros(), v: SVector::zeros() }
    }

    pub fn v_b(&self) -> Vec3 {
        Vec3::new(self.v[0], self.v[1], self.v[2])
    }

    pub fn omega_b(&self) -> Vec3 {
        Vec3::new(self.v[3], self.v[4], self.v[5])
    }

    pub fn qd(&self) -> SVector<f64, N> {
        self.v.fixed_rows::<N>(6).into_owned()
    }

    /// True when every entry is finite.
    pub fn is_finite(&self) -> bool {
        self.p.iter().chain(self.r.iter()).chain(self.q.iter()).chain(self.v.iter()).all(|x| x.is_finite())
    }
}
