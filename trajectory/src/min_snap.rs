//! Minimum-snap interpolation in R^D: degree-9 polynomial segments through knots
//! `(t_i, y_i)`, `t_0 < t_1 < … < t_n`, continuous to the 4th derivative (snap), with
//! derivatives 1..=4 zero at the first and the last knot.
//!
//! Each segment is the degree-9 Hermite interpolant of the derivatives 0..=4 at its two ends
//! (in the normalised time `s = (t − t_i)/T_i ∈ [0, 1]`, `T_i = t_{i+1} − t_i`). The values are
//! the knots'; the derivatives 1..=4 at the interior knots are free and chosen to minimise
//! `∫ |d⁴y/dt⁴|² dt` over the whole interval (the unconstrained QP of Richter, Bry, Roy).
//! Sharing them makes the curve C⁴ by construction; the optimality conditions form a
//! symmetric positive-definite block-tridiagonal system with 4×4 blocks (one block row per
//! interior knot, the same matrix for every axis), solved by block Cholesky elimination.
//! The derivation is in `docs/spec/trajectory.md`.
//!
//! Before `t_0` the curve holds `y_0`, after `t_n` it holds `y_n`, with zero derivatives: this
//! continues it C⁴ since the end derivatives are zero. A single knot is a constant.

use nalgebra::{Cholesky, Matrix4, SMatrix, SVector, U4};
use std::fmt;

/// Degree of every segment.
pub const SEGMENT_DEGREE: usize = 9;
/// The highest derivative [`MinSnap::eval_all`] returns (and the highest one continuous by construction).
pub const MAX_DERIVATIVE: usize = 4;

/// Rows 5..=9 of the Hermite map, times 24: the monomial coefficients `c_5..c_9` of
/// `y(s) = Σ c_m s^m` from `z = [y(0), y'(0), …, y''''(0), y(1), …, y''''(1)]` (derivatives in s);
/// `c_k = z_k / k!` for k < 5.
const HERMITE_24: [[f64; 10]; 5] = [
    [-3024.0, -1680.0, -420.0, -60.0, -5.0, 3024.0, -1344.0, 252.0, -24.0, 1.0],
    [10080.0, 5376.0, 1260.0, 160.0, 10.0, -10080.0, 4704.0, -924.0, 92.0, -4.0],
    [-12960.0, -6720.0, -1512.0, -180.0, -10.0, 12960.0, -6240.0, 1272.0, -132.0, 6.0],
    [7560.0, 3840.0, 840.0, 96.0, 5.0, -7560.0, 3720.0, -780.0, 84.0, -4.0],
    [-1680.0, -840.0, -180.0, -20.0, -1.0, 1680.0, -840.0, 180.0, -20.0, 1.0],
];

/// The snap Gram matrix in the Hermite coordinates `z`, times 198:
/// `∫₀¹ (d⁴y/ds⁴)² ds = zᵀ Q z` with `Q = SNAP_GRAM_198 / 198` (exact rationals).
const SNAP_GRAM_198: [[f64; 10]; 10] = [
    [32659200.0, 16329600.0, 3356640.0, 317520.0, 7560.0, -32659200.0, 16329600.0, -3356640.0, 317520.0, -7560.0],
    [16329600.0, 8386560.0, 1789200.0, 178560.0, 4440.0, -16329600.0, 7943040.0, -1567440.0, 138960.0, -3120.0],
    [3356640.0, 1789200.0, 403200.0, 43920.0, 1140.0, -3356640.0, 1567440.0, -292320.0, 24120.0, -480.0],
    [317520.0, 178560.0, 43920.0, 5760.0, 156.0, -317520.0, 138960.0, -24120.0, 1800.0, -24.0],
    [7560.0, 4440.0, 1140.0, 156.0, 10.0, -7560.0, 3120.0, -480.0, 24.0, 1.0],
    [-32659200.0, -16329600.0, -3356640.0, -317520.0, -7560.0, 32659200.0, -16329600.0, 3356640.0, -317520.0, 7560.0],
    [16329600.0, 7943040.0, 1567440.0, 138960.0, 3120.0, -16329600.0, 8386560.0, -1789200.0, 178560.0, -4440.0],
    [-3356640.0, -1567440.0, -292320.0, -24120.0, -480.0, 3356640.0, -1789200.0, 403200.0, -43920.0, 1140.0],
    [317520.0, 138960.0, 24120.0, 1800.0, 24.0, -317520.0, 178560.0, -43920.0, 5760.0, -156.0],
    [-7560.0, -3120.0, -480.0, -24.0, 1.0, 7560.0, -4440.0, 1140.0, -156.0, 10.0],
];

/// `m! / (m − k)!` for m = 0..=9, k = 0..=4 (0 for k > m).
const FALLING: [[f64; 5]; 10] = {
    let mut t = [[0.0; 5]; 10];
    let mut m = 0;
    while m < 10 {
        let mut k = 0;
        let mut f = 1.0;
        while k < 5 && k <= m {
            t[m][k] = f;
            f *= (m - k) as f64;
            k += 1;
        }
        m += 1;
    }
    t
};

const INV_FACTORIAL: [f64; 5] = [1.0, 1.0, 0.5, 1.0 / 6.0, 1.0 / 24.0];

/// A knot table the spline cannot be built from. `knot` is 0-based.
#[derive(Clone, Debug, PartialEq)]
pub struct SplineError {
    pub knot: usize,
    pub message: String,
}

impl fmt::Display for SplineError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "knot {}: {}", self.knot, self.message)
    }
}

impl std::error::Error for SplineError {}

/// One segment: `1/T` and, per axis, the monomial coefficients in `s = (t − t_i)/T` (`left`)
/// and in `σ = 1 − s` (`right`), each from the exact end data; the nearer end's form is
/// evaluated (the values at the knots are then exact, and no form is used beyond half the segment).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Segment<const D: usize> {
    inv_dt: f64,
    left: [[f64; 10]; D],
    right: [[f64; 10]; D],
}

/// The monomial coefficients of the Hermite interpolant of `z` (derivatives 0..=4 in s at s = 0, then at s = 1).
fn hermite(z: &[f64; 10]) -> [f64; 10] {
    let mut c = [0.0; 10];
    for k in 0..5 {
        c[k] = z[k] * INV_FACTORIAL[k];
    }
    for (r, row) in HERMITE_24.iter().enumerate() {
        c[5 + r] = row.iter().zip(z).map(|(h, z)| h * z).sum::<f64>() / 24.0;
    }
    c
}

/// The minimum-snap spline through a knot table (see the module doc).
#[derive(Clone, Debug, PartialEq)]
pub struct MinSnap<const D: usize> {
    times: Vec<f64>,
    segments: Vec<Segment<D>>,
    first: SVector<f64, D>,
    last: SVector<f64, D>,
}

/// Where a time falls.
enum Place {
    Before,
    After,
    In(usize, f64),
}

/// The (scaled) weight of `z_j z_k` in one segment's cost `∫ |d⁴y/dt⁴|² dt` when `z` holds the
/// derivatives in real time: `Q_jk T^(j%5 + k%5 − 7)`, times `t_ref⁷` (a common factor that keeps
/// the numbers in range).
fn weight(j: usize, k: usize, dt: f64, t_ref: f64) -> f64 {
    SNAP_GRAM_198[j][k] / 198.0 * dt.powi(((j % 5) + (k % 5)) as i32) * (t_ref / dt).powi(7)
}

impl<const D: usize> MinSnap<D> {
    /// The spline through `values[i]` at `times[i]`. Errors: no knots, lengths differ, a
    /// non-finite number, times not strictly increasing, or a numerically singular system
    /// (segment durations too disparate).
    pub fn new(times: &[f64], values: &[SVector<f64, D>]) -> Result<Self, SplineError> {
        Self::with_stops(times, values, &[])
    }

    /// As [`MinSnap::new`], and the curve also comes to rest (derivatives 1..=4 zero) at every
    /// interior knot `i` with `stops[i]` (missing entries: no stop). The pieces between stops are
    /// then independent minimum-snap curves.
    pub fn with_stops(times: &[f64], values: &[SVector<f64, D>], stops: &[bool]) -> Result<Self, SplineError> {
        let err = |knot: usize, message: String| SplineError { knot, message };
        if times.is_empty() {
            return Err(err(0, "no knots".into()));
        }
        if times.len() != values.len() {
            return Err(err(0, format!("{} times but {} values", times.len(), values.len())));
        }
        for (i, (t, y)) in times.iter().zip(values).enumerate() {
            if !t.is_finite() || !y.iter().all(|v| v.is_finite()) {
                return Err(err(i, format!("non-finite time or value (t = {t}, y = {:?})", y.as_slice())));
            }
            if i > 0 && !(*t > times[i - 1]) {
                return Err(err(i, format!("time {t} is not after the previous knot's {}", times[i - 1])));
            }
        }
        let n = times.len();
        let (first, last) = (values[0], values[n - 1]);
        if n == 1 {
            return Ok(MinSnap { times: times.to_vec(), segments: Vec::new(), first, last });
        }
        let dts: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
        let t_ref = dts.iter().copied().fold(f64::INFINITY, f64::min);
        // derivatives 1..=4 (real time) at every knot; zero at both ends
        let mut derivs = vec![SMatrix::<f64, 4, D>::zeros(); n];
        let m = n - 2; // interior knots 1..=n−2 ↔ unknowns 0..m
        if m > 0 {
            let w = |seg: usize, j: usize, k: usize| weight(j, k, dts[seg], t_ref);
            // A_uu, the coupling B_u (knot u+1 to u+2) and the right-hand side b_u
            let mut diag = Vec::with_capacity(m);
            let mut upper = Vec::with_capacity(m);
            let mut rhs = Vec::with_capacity(m);
            for u in 0..m {
                let i = u + 1; // the knot; segment i−1 ends at it, segment i starts at it
                let (l, r) = (i - 1, i);
                if stops.get(i).copied().unwrap_or(false) {
                    // x_u = 0: an identity row, decoupled from the neighbours (whose equations
                    // keep their own terms of y_i only)
                    diag.push(Matrix4::identity());
                    upper.push(Matrix4::zeros());
                    if u > 0 {
                        upper[u - 1] = Matrix4::zeros();
                    }
                    rhs.push(SMatrix::<f64, 4, D>::zeros());
                    continue;
                }
                diag.push(Matrix4::from_fn(|a, b| w(l, 6 + a, 6 + b) + w(r, 1 + a, 1 + b)));
                upper.push(Matrix4::from_fn(|a, b| w(r, 1 + a, 6 + b)));
                rhs.push(SMatrix::<f64, 4, D>::from_fn(|a, d| {
                    -(w(l, 6 + a, 0) * values[i - 1][d]
                        + (w(l, 6 + a, 5) + w(r, 1 + a, 0)) * values[i][d]
                        + w(r, 1 + a, 5) * values[i + 1][d])
                }));
            }
            // block elimination: D_u = A_uu − B_{u−1}ᵀ D_{u−1}⁻¹ B_{u−1}, y_u = b_u − B_{u−1}ᵀ D_{u−1}⁻¹ y_{u−1}
            let mut factors: Vec<Cholesky<f64, U4>> = Vec::with_capacity(m);
            for u in 0..m {
                let (mut d, mut y) = (diag[u], rhs[u]);
                if u > 0 {
                    let bp: Matrix4<f64> = upper[u - 1];
                    d -= bp.transpose() * factors[u - 1].solve(&bp);
                    y -= bp.transpose() * factors[u - 1].solve(&rhs[u - 1]);
                }
                rhs[u] = y;
                let d = (d + d.transpose()) * 0.5;
                let f = Cholesky::new(d).ok_or_else(|| {
                    err(u + 1, "the minimum-snap system is numerically singular (segment durations too disparate)".into())
                })?;
                factors.push(f);
            }
            // back substitution: D_u x_u = y_u − B_u x_{u+1}
            for u in (0..m).rev() {
                let y = if u + 1 < m { rhs[u] - upper[u] * derivs[u + 2] } else { rhs[u] };
                derivs[u + 1] = factors[u].solve(&y);
            }
        }
        let mut segments = Vec::with_capacity(n - 1);
        for (i, &dt) in dts.iter().enumerate() {
            let (mut left, mut right) = ([[0.0; 10]; D], [[0.0; 10]; D]);
            for d in 0..D {
                // z: derivatives in s (d^k y/ds^k = T^k d^k y/dt^k) at both ends; zr the same
                // in σ = 1 − s (d/dσ = −d/ds, the ends swapped)
                let (mut z, mut zr) = ([0.0; 10], [0.0; 10]);
                for (end, knot) in [i, i + 1].into_iter().enumerate() {
                    let mut p = 1.0;
                    for k in 0..5 {
                        let v = if k == 0 { values[knot][d] } else { derivs[knot][(k - 1, d)] * p };
                        z[5 * end + k] = v;
                        zr[5 * (1 - end) + k] = if k % 2 == 0 { v } else { -v };
                        p *= dt;
                    }
                }
                left[d] = hermite(&z);
                right[d] = hermite(&zr);
            }
            if !left.iter().chain(&right).flatten().all(|v| v.is_finite()) {
                return Err(err(i, "non-finite polynomial coefficients (segment durations too disparate)".into()));
            }
            segments.push(Segment { inv_dt: 1.0 / dt, left, right });
        }
        Ok(MinSnap { times: times.to_vec(), segments, first, last })
    }

    /// The knot times.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    fn place(&self, t: f64) -> Place {
        let n = self.times.len();
        if !(t > self.times[0]) {
            return Place::Before; // also NaN
        }
        if t >= self.times[n - 1] {
            return Place::After;
        }
        // the last knot ≤ t: in 0..n−1 since t_0 < t < t_{n−1}
        let i = self.times.partition_point(|&x| x <= t) - 1;
        Place::In(i, (t - self.times[i]) * self.segments[i].inv_dt)
    }

    /// Value and derivatives 1..=4 (real time) on segment `seg` at `s ∈ [0, 1]`.
    fn segment_eval(&self, seg: usize, s: f64) -> [SVector<f64, D>; 5] {
        let g = &self.segments[seg];
        // d/dt = (1/T) d/ds = −(1/T) d/dσ
        let (c, x, step) = if s <= 0.5 { (&g.left, s, g.inv_dt) } else { (&g.right, 1.0 - s, -g.inv_dt) };
        let mut out = [SVector::<f64, D>::zeros(); 5];
        let mut scale = 1.0;
        for (k, o) in out.iter_mut().enumerate() {
            for d in 0..D {
                let mut acc = 0.0;
                for m in (k..10).rev() {
                    acc = acc * x + c[d][m] * FALLING[m][k];
                }
                o[d] = acc * scale;
            }
            scale *= step;
        }
        out
    }

    /// `[y, ẏ, ÿ, y⃛, y⁗](t)`; holds the first/last knot (zero derivatives) outside `[t_0, t_n]`.
    pub fn eval_all(&self, t: f64) -> [SVector<f64, D>; 5] {
        let hold = |y: SVector<f64, D>| {
            let mut out = [SVector::<f64, D>::zeros(); 5];
            out[0] = y;
            out
        };
        match self.place(t) {
            Place::Before => hold(self.first),
            Place::After => hold(self.last),
            Place::In(seg, s) => self.segment_eval(seg, s),
        }
    }

    /// The left limit at knot `i ≥ 1` (the end of segment i−1) and the right limit at knot
    /// `i ≤ n − 1` (the start of segment i); `None` where the knot has no such side.
    pub fn knot_limits(&self, i: usize) -> (Option<[SVector<f64, D>; 5]>, Option<[SVector<f64, D>; 5]>) {
        let left = (i >= 1 && i <= self.segments.len()).then(|| self.segment_eval(i - 1, 1.0));
        let right = (i < self.segments.len()).then(|| self.segment_eval(i, 0.0));
        (left, right)
    }

    /// `∫ |d⁴y/dt⁴|² dt` per axis over `[t_0, t_n]` (the minimised cost).
    pub fn snap_cost(&self) -> SVector<f64, D> {
        let mut cost = SVector::<f64, D>::zeros();
        for g in &self.segments {
            for d in 0..D {
                let mut acc = 0.0;
                for a in 4..10 {
                    for b in 4..10 {
                        acc += g.left[d][a] * g.left[d][b] * FALLING[a][4] * FALLING[b][4] / (a + b - 7) as f64;
                    }
                }
                cost[d] += acc * g.inv_dt.powi(7);
            }
        }
        cost
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector, Vector1, Vector3};

    fn table() -> (Vec<f64>, Vec<Vector3<f64>>) {
        let times = vec![0.0, 0.7, 1.9, 2.4, 3.8, 4.5];
        let values = vec![
            Vector3::new(0.0, 1.0, -0.5),
            Vector3::new(0.4, 0.2, 0.3),
            Vector3::new(1.5, -0.6, 0.9),
            Vector3::new(1.2, 0.1, 0.2),
            Vector3::new(-0.3, 0.8, 0.0),
            Vector3::new(0.5, 0.5, 1.1),
        ];
        (times, values)
    }

    /// An independent solution: all 10 monomial coefficients of every segment (in the local
    /// real time τ = t − t_i) as unknowns, the cost's Hessian, the interpolation, continuity
    /// and end conditions as equality constraints, one dense KKT system. Returns the
    /// coefficients per segment and the cost.
    fn dense_solution(times: &[f64], values: &[f64], stops: &[bool]) -> (Vec<[f64; 10]>, f64) {
        let ns = times.len() - 1;
        let nu = 10 * ns;
        let mut rows: Vec<(Vec<(usize, f64)>, f64)> = Vec::new();
        // derivative k of segment g at τ as a row
        let drow = |g: usize, k: usize, tau: f64| -> Vec<(usize, f64)> {
            (k..10).map(|m| (10 * g + m, FALLING[m][k] * tau.powi((m - k) as i32))).collect()
        };
        for g in 0..ns {
            let dt = times[g + 1] - times[g];
            rows.push((drow(g, 0, 0.0), values[g]));
            rows.push((drow(g, 0, dt), values[g + 1]));
            if g + 1 < ns {
                for k in 1..5 {
                    let mut r = drow(g, k, dt);
                    r.extend(drow(g + 1, k, 0.0).into_iter().map(|(j, v)| (j, -v)));
                    rows.push((r, 0.0));
                }
            }
        }
        for k in 1..5 {
            rows.push((drow(0, k, 0.0), 0.0));
            rows.push((drow(ns - 1, k, times[ns] - times[ns - 1]), 0.0));
        }
        let interior_stops = (1..ns).filter(|&i| stops.get(i).copied().unwrap_or(false)).count();
        for i in (1..ns).filter(|&i| stops.get(i).copied().unwrap_or(false)) {
            for k in 1..5 {
                rows.push((drow(i, k, 0.0), 0.0));
            }
        }
        let nc = rows.len();
        assert_eq!(nc + 4 * (ns - 1 - interior_stops), nu, "constraint count");
        let mut kkt = DMatrix::<f64>::zeros(nu + nc, nu + nc);
        let mut rhs = DVector::<f64>::zeros(nu + nc);
        for g in 0..ns {
            let dt = times[g + 1] - times[g];
            for a in 4..10 {
                for b in 4..10 {
                    let h = FALLING[a][4] * FALLING[b][4] * dt.powi((a + b - 7) as i32) / (a + b - 7) as f64;
                    kkt[(10 * g + a, 10 * g + b)] = 2.0 * h;
                }
            }
        }
        for (c, (r, v)) in rows.iter().enumerate() {
            for &(j, a) in r {
                kkt[(nu + c, j)] += a;
                kkt[(j, nu + c)] += a;
            }
            rhs[nu + c] = *v;
        }
        let sol = kkt.lu().solve(&rhs).expect("KKT system solvable");
        let coeffs: Vec<[f64; 10]> = (0..ns).map(|g| std::array::from_fn(|m| sol[10 * g + m])).collect();
        let mut cost = 0.0;
        for g in 0..ns {
            let dt = times[g + 1] - times[g];
            for a in 4..10 {
                for b in 4..10 {
                    cost += coeffs[g][a] * coeffs[g][b] * FALLING[a][4] * FALLING[b][4] * dt.powi((a + b - 7) as i32) / (a + b - 7) as f64;
                }
            }
        }
        (coeffs, cost)
    }

    /// (a) The interior derivatives 1..=4 and the cost against the dense KKT solution.
    #[test]
    fn matches_the_dense_kkt_solution() {
        let (times, values) = table();
        let s = MinSnap::new(&times, &values).unwrap();
        let cost = s.snap_cost();
        for d in 0..3 {
            let axis: Vec<f64> = values.iter().map(|v| v[d]).collect();
            let (coeffs, dense_cost) = dense_solution(&times, &axis, &[]);
            assert!((cost[d] - dense_cost).abs() <= 1e-8 * dense_cost, "axis {d}: cost {} vs {dense_cost}", cost[d]);
            for i in 1..times.len() - 1 {
                let e = s.eval_all(times[i]);
                for k in 1..5 {
                    let dense = coeffs[i][k] * FALLING[k][k];
                    let scale = (0..times.len() - 1).map(|g| (coeffs[g][k] * FALLING[k][k]).abs()).fold(0.0, f64::max);
                    assert!((e[k][d] - dense).abs() <= 1e-8 * scale, "axis {d} knot {i} derivative {k}: {} vs {dense}", e[k][d]);
                }
            }
        }
    }

    /// Stops (rest at chosen interior knots) against the dense solution with those rests as
    /// extra constraints.
    #[test]
    fn stops_match_the_dense_kkt_solution() {
        let (times, values) = table();
        let stops = [false, false, true, false, true, false];
        let s = MinSnap::with_stops(&times, &values, &stops).unwrap();
        let cost = s.snap_cost();
        assert!(cost[0] > MinSnap::new(&times, &values).unwrap().snap_cost()[0]);
        for d in 0..3 {
            let axis: Vec<f64> = values.iter().map(|v| v[d]).collect();
            let (coeffs, dense_cost) = dense_solution(&times, &axis, &stops);
            assert!((cost[d] - dense_cost).abs() <= 1e-8 * dense_cost, "axis {d}: cost {} vs {dense_cost}", cost[d]);
            for i in 1..times.len() - 1 {
                let (l, r) = s.knot_limits(i);
                let (l, r) = (l.unwrap(), r.unwrap());
                for k in 1..5 {
                    let dense = coeffs[i][k] * FALLING[k][k];
                    let scale = (0..times.len() - 1).map(|g| (coeffs[g][k] * FALLING[k][k]).abs()).fold(0.0, f64::max);
                    assert!((r[k][d] - dense).abs() <= 1e-8 * scale, "axis {d} knot {i} derivative {k}: {} vs {dense}", r[k][d]);
                    assert!((l[k][d] - r[k][d]).abs() <= 1e-9 * scale);
                    if stops[i] {
                        assert_eq!(r[k][d], 0.0);
                    }
                }
            }
        }
    }

    /// (b) Every derivative against central differences of the next lower one.
    #[test]
    fn derivatives_match_finite_differences() {
        let (times, values) = table();
        let s = MinSnap::new(&times, &values).unwrap();
        let h = 1e-5;
        let samples: Vec<f64> = (0..200).map(|j| 0.01 + 4.48 * j as f64 / 199.0).collect();
        let mut scale = [0.0f64; 5];
        for &t in &samples {
            let e = s.eval_all(t);
            for k in 0..5 {
                scale[k] = scale[k].max(e[k].amax());
            }
        }
        for &t in &samples {
            if times.iter().any(|&tk| (t - tk).abs() < 2.0 * h) {
                continue;
            }
            let (a, e, b) = (s.eval_all(t - h), s.eval_all(t), s.eval_all(t + h));
            for k in 1..5 {
                let fd = (b[k - 1] - a[k - 1]) / (2.0 * h);
                let err = (fd - e[k]).amax();
                assert!(err <= 1e-7 * scale[k], "t {t} derivative {k}: error {err}, scale {}", scale[k]);
            }
        }
    }

    /// (c) Continuity of derivatives 0..=4 at every knot (left vs right limit) and interpolation.
    #[test]
    fn continuous_at_knots_and_interpolating() {
        let (times, values) = table();
        let s = MinSnap::new(&times, &values).unwrap();
        let n = times.len();
        let mut scale = [0.0f64; 5];
        for i in 0..n {
            let (l, r) = s.knot_limits(i);
            for e in [l, r].into_iter().flatten() {
                for k in 0..5 {
                    scale[k] = scale[k].max(e[k].amax());
                }
            }
        }
        for i in 0..n {
            let hold = s.eval_all(if i == 0 { times[0] - 1.0 } else { times[n - 1] + 1.0 });
            let (l, r) = s.knot_limits(i);
            // the hold outside is the missing side at the ends
            let (l, r) = (l.unwrap_or(hold), r.unwrap_or(hold));
            for k in 0..5 {
                let err = (l[k] - r[k]).amax();
                assert!(err <= 1e-9 * scale[k], "knot {i} derivative {k}: left {} right {}", l[k], r[k]);
            }
            assert_eq!(s.eval_all(times[i])[0], values[i], "knot {i}");
            assert!((l[0] - values[i]).amax() <= 1e-12 * scale[0]);
        }
    }

    /// (d) Two knots: the rest-to-rest smoothstep y0 + (y1 − y0)(126s⁵ − 420s⁶ + 540s⁷ − 315s⁸ + 70s⁹).
    #[test]
    fn two_knots_are_the_degree_9_smoothstep() {
        let (t0, dt) = (0.5, 2.0);
        let s = MinSnap::new(&[t0, t0 + dt], &[Vector1::new(0.0), Vector1::new(1.0)]).unwrap();
        let c = [0.0, 0.0, 0.0, 0.0, 0.0, 126.0, -420.0, 540.0, -315.0, 70.0];
        for j in 0..=20 {
            let u = j as f64 / 20.0;
            let e = s.eval_all(t0 + u * dt);
            for k in 0..5 {
                let exact: f64 = (k..10).map(|m| c[m] * FALLING[m][k] * u.powi((m - k) as i32)).sum::<f64>() / dt.powi(k as i32);
                assert!((e[k][0] - exact).abs() < 1e-12 * (1.0 + exact.abs()), "s {u} derivative {k}: {} vs {exact}", e[k][0]);
            }
        }
        // the numbers of docs/spec/trajectory.md: 0 → 1 over 2 s
        let mid = s.eval_all(t0 + 1.0);
        assert!((mid[0][0] - 0.5).abs() < 1e-15 && (mid[1][0] - 1.23046875).abs() < 1e-14 && (mid[3][0] + 9.84375).abs() < 1e-12);
        let q = s.eval_all(t0 + 0.5);
        let expect = [0.04892730712890625, 0.3893280029296875, 2.076416015625, 4.15283203125, -27.685546875];
        for k in 0..5 {
            assert!((q[k][0] - expect[k]).abs() < 1e-12 * (1.0 + expect[k].abs()), "derivative {k}: {}", q[k][0]);
        }
        assert!((s.snap_cost()[0] - 14175.0 / 11.0).abs() < 1e-9);
    }

    #[test]
    fn holds_outside_and_single_knot() {
        let (times, values) = table();
        let s = MinSnap::new(&times, &values).unwrap();
        let before = s.eval_all(-3.0);
        let after = s.eval_all(9.0);
        assert_eq!(before[0], values[0]);
        assert_eq!(after[0], values[5]);
        assert!(before[1..].iter().chain(&after[1..]).all(|v| v.amax() == 0.0));
        assert_eq!(s.eval_all(f64::NAN)[0], values[0]);
        let one = MinSnap::new(&[1.0], &[Vector1::new(2.5)]).unwrap();
        for t in [0.0, 1.0, 2.0] {
            let e = one.eval_all(t);
            assert_eq!(e[0][0], 2.5);
            assert!(e[1..].iter().all(|v| v[0] == 0.0));
        }
        assert_eq!(one.snap_cost()[0], 0.0);
    }

    #[test]
    fn rejects_bad_tables() {
        let v = |x: f64| Vector1::new(x);
        assert_eq!(MinSnap::<1>::new(&[], &[]).unwrap_err().knot, 0);
        assert!(MinSnap::new(&[0.0, 1.0], &[v(0.0)]).unwrap_err().message.contains("values"));
        let e = MinSnap::new(&[0.0, 1.0, 1.0], &[v(0.0), v(1.0), v(2.0)]).unwrap_err();
        assert_eq!(e.knot, 2);
        assert!(e.message.contains("not after"));
        let e = MinSnap::new(&[0.0, 1.0, 2.0], &[v(0.0), v(f64::NAN), v(2.0)]).unwrap_err();
        assert_eq!(e.knot, 1);
        assert!(e.to_string().starts_with("knot 1: non-finite"));
    }

    /// Widely different segment durations (a 0.05 s step next to a 20 s leg) still give a C⁴
    /// interpolant to rounding.
    #[test]
    fn disparate_durations() {
        let times = [0.0, 0.05, 1.05, 21.05, 21.55];
        let values: Vec<Vector1<f64>> = [0.0, 0.01, 1.0, -2.0, 0.0].iter().map(|&x| Vector1::new(x)).collect();
        let s = MinSnap::new(&times, &values).unwrap();
        for (i, &t) in times.iter().enumerate() {
            assert!((s.eval_all(t)[0][0] - values[i][0]).abs() < 1e-12);
            if let (Some(l), Some(r)) = s.knot_limits(i) {
                for k in 0..5 {
                    assert!((l[k][0] - r[k][0]).abs() <= 1e-9 * (1.0 + r[k][0].abs()), "knot {i} derivative {k}");
                }
            }
        }
    }
}
