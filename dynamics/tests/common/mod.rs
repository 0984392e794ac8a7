//! Helpers shared by the dynamics tests: a tiny deterministic RNG and random states.
#![allow(dead_code)] // shared by several test crates, each using part of it

use dynamics::lie::so3_exp_and_v;
use dynamics::spatial::Vec3;
use dynamics::{Model, State};
use nalgebra::SVector;

/// SplitMix64: deterministic, dependency-free.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
    pub fn vec3(&mut self, s: f64) -> Vec3 {
        Vec3::new(self.uniform(-s, s), self.uniform(-s, s), self.uniform(-s, s))
    }
}

/// A random state with joints inside their limits (±π for unlimited joints).
pub fn random_state<const N: usize, const NV: usize>(model: &Model<N, NV>, rng: &mut Rng) -> State<N, NV> {
    let (r, _) = so3_exp_and_v(&rng.vec3(3.0));
    let mut q = SVector::<f64, N>::zeros();
    for (j, b) in model.bodies.iter().enumerate() {
        let (lo, hi) = if b.lower.is_finite() { (b.lower, b.upper) } else { (-std::f64::consts::PI, std::f64::consts::PI) };
        q[j] = rng.uniform(lo, hi);
    }
    let mut v = SVector::<f64, NV>::zeros();
    for k in 0..NV {
        v[k] = rng.uniform(-1.5, 1.5);
    }
    State { p: rng.vec3(5.0), r, q, v }
}
