//! Carrying a reference sample forward in time by its own derivatives (the controller's
//! prediction to a later time than the inputs', under a Jacobi master): each chain is
//! continued by its Taylor polynomial to the highest derivative it holds; the orientation on
//! SO(3) by `R(t + h) = exp(hat(ω h + ω̇ h²/2)) R(t)` (world ω, exact to second order).

use crate::{b1d_of_heading, RefSample, V3};
use dynamics::lie::so3_exp_and_v;

/// `Σ_{j ≥ k} c[j] h^{j−k} / (j−k)!`: the k-th derivative of the Taylor polynomial of `c` at `h`.
fn shift<T, const N: usize>(c: &[T; N], h: f64) -> [T; N]
where
    T: Copy + std::ops::Add<Output = T> + std::ops::Mul<f64, Output = T>,
{
    std::array::from_fn(|k| {
        let mut acc = c[k];
        let mut f = 1.0;
        for (j, cj) in c.iter().enumerate().skip(k + 1) {
            f *= h / (j - k) as f64;
            acc = acc + *cj * f;
        }
        acc
    })
}

impl RefSample {
    /// The sample `h` seconds later (h may be negative), continued by its derivatives.
    pub fn advanced(&self, h: f64) -> RefSample {
        if h == 0.0 {
            return *self;
        }
        let (rot, _) = so3_exp_and_v(&(self.w_ed * h + self.dw_ed * (0.5 * h * h)));
        let heading = shift(&self.heading, h);
        RefSample {
            x_ed: shift(&self.x_ed, h),
            r_ed: rot * self.r_ed,
            w_ed: self.w_ed + self.dw_ed * h,
            dw_ed: self.dw_ed,
            x_d: shift::<V3, 5>(&self.x_d, h),
            b1d: b1d_of_heading(&heading),
            heading,
            q3: shift(&self.q3, h),
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::ReferenceParams;

    /// Against the analytic paper reference: the error of a continuation by h shrinks as
    /// h^(n+1) for a chain of n derivatives (halving h divides it by ≈ 2^(n+1)).
    #[test]
    fn continuation_converges_at_the_order_of_each_chain() {
        let p = ReferenceParams::default();
        let t = 1.3;
        let s = p.eval(t);
        let err = |h: f64| {
            let a = s.advanced(h);
            let e = p.eval(t + h);
            [
                (a.x_ed[0] - e.x_ed[0]).norm(),
                (a.x_d[0] - e.x_d[0]).norm(),
                (a.r_ed - e.r_ed).norm(),
                (a.w_ed - e.w_ed).norm(),
                (a.heading[0] - e.heading[0]).abs() + (a.b1d[0] - e.b1d[0]).norm(),
            ]
        };
        // orders: x_ed 3, x_d 5 (longer steps: its error is at rounding below 0.01 s), R 3,
        // ω 2; the heading is linear in t (exact)
        for (i, order) in [3.0, 5.0, 3.0, 2.0].iter().enumerate() {
            let h = if i == 1 { 0.04 } else { 2e-3 };
            let (e1, e2) = (err(h), err(h / 2.0));
            let ratio = e1[i] / e2[i];
            assert!((ratio.log2() - order).abs() < 0.3, "chain {i}: ratio {ratio}, errors {} {}", e1[i], e2[i]);
        }
        assert!(err(0.01)[4] < 1e-14, "heading {}", err(0.01)[4]);
        assert_eq!(s.advanced(0.0), s);
    }
}
