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

    /// Equal to `other` to the last bit (so that anything computed from one is the other's:
    /// unlike `==`, `0.0` and `-0.0` differ and a NaN equals itself).
    pub fn same_bits(&self, other: &Self) -> bool {
        let a = self.p.iter().chain(self.r.iter()).chain(self.q.iter()).chain(self.v.iter());
        let b = other.p.iter().chain(other.r.iter()).chain(other.q.iter()).chain(other.v.iter());
        a.zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
    }

    /// True when every entry is finite.
    pub fn is_finite(&self) -> bool {
        self.p.iter().chain(self.r.iter()).chain(self.q.iter()).chain(self.v.iter()).all(|x| x.is_finite())
    }
}

#[cfg(test)]
mod tests {
    type S = super::State<2, 8>;

    #[test]
    fn same_bits_tells_signed_zeros_apart_and_a_nan_from_nothing_else() {
        let a = S::zero();
        let mut b = a;
        assert!(a.same_bits(&b));
        b.v[7] = -0.0;
        assert!(a == b && !a.same_bits(&b));
        b.v[7] = f64::NAN;
        let c = b;
        assert!(b != c && b.same_bits(&c));
        b.q[1] = 1e-300;
        assert!(!b.same_bits(&c));
    }
}
