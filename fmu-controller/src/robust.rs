//! Beyond the paper (off by default): what makes the law survive a first-order actuator lag
//! on thrust and body torques and an unmodelled base torque (the rotor gyroscope).
//!
//! - **Actuator model and lag inversion.** The controller runs its own copy of the lag
//!   `T_a ȧ = c − a` (thrust and the three body torques, exact over each held sample) and
//!   commands `c = a + (u − a)/α`, `α = 1 − e^(−h/T_a)`: the applied value reaches the law's
//!   `u` one sample later. It only works if the loops that drive these channels are slow
//!   enough that `c` stays within the limits (see the attitude gains of the scenario).
//! - **Momentum observer on the base angular channel.** With `p = Λ22 ω_b`, (5b) and (6) give
//!   `ṗ = Γ22ᵀ ω_b − Γ23 ρ + u'2 + d`, `d` the unmodelled base torque in the transformed
//!   coordinates (rows 3..6 of `S2` are the identity, so `d` is the body torque itself). The
//!   residual `r = K_o (p − p(0) − ∫ (Γ22ᵀ ω_b − Γ23 ρ + u'2,applied + r) dt)` obeys
//!   `ṙ = K_o (d − r)`; `u2` subtracts it.

use crate::types::*;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobustParams {
    /// Time constant of the actuator lag the controller compensates, s (0: off).
    pub lag_time_constant: f64,
    /// Bandwidth `K_o` of the base-torque observer, 1/s (0: off).
    pub observer_gain: f64,
}

impl Default for RobustParams {
    fn default() -> Self {
        RobustParams { lag_time_constant: 0.0, observer_gain: 0.0 }
    }
}

/// The state the robustification carries from one sample to the next.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct RobustState {
    /// Estimated applied thrust and body torques (set from the first command).
    pub applied: Option<[f64; 4]>,
    /// Observer: `p(0)`, the integral, and what the last evaluation will integrate.
    pub p0: Option<V3>,
    pub integral: V3,
    pub pending_rate: V3,
    /// The last commands sent (thrust, body torques), held over the next step.
    pub pending_command: [f64; 4],
    /// The observer's current estimate of the base torque.
    pub estimate: V3,
}

impl RobustState {
    /// Advances the actuator model and the observer over a held step of length `h`.
    pub fn advance(&mut self, p: &RobustParams, h: f64) {
        if p.lag_time_constant > 0.0 {
            let e = (-h / p.lag_time_constant).exp();
            let c = self.pending_command;
            let a = self.applied.get_or_insert(c);
            for k in 0..4 {
                a[k] = c[k] + (a[k] - c[k]) * e;
            }
        }
        if p.observer_gain > 0.0 {
            self.integral += self.pending_rate * h;
        }
    }

    /// Observer: updates the estimate of the base torque from `p_b = Λ22 ω_b` and subtracts
    /// it from the attitude loop's `u2` (16) (no-op when the observer is off).
    pub fn cancel_observed_torque(&mut self, p: &RobustParams, p_b: &V3, u2: &mut V3) {
        if p.observer_gain > 0.0 {
            let p0 = *self.p0.get_or_insert(*p_b);
            self.estimate = (p_b - p0 - self.integral) * p.observer_gain;
            *u2 -= self.estimate;
        }
    }

    /// Lag compensation: replaces thrust and body torques (entries 2..6 of the generalized
    /// force) by the commands that bring the applied values there in one sample.
    pub fn compensate_lag(&self, p: &RobustParams, h: f64, gen: &mut V13) {
        let desired = [gen[2], gen[3], gen[4], gen[5]];
        let cmd = self.invert(p, h, desired);
        gen[2] = cmd[0];
        gen[3] = cmd[1];
        gen[4] = cmd[2];
        gen[5] = cmd[3];
    }

    /// Records the commands sent (held over the next sample) and, with the observer on, the
    /// rate its integral takes: `Γ22ᵀ ω_b − Γ23 ρ` (`free_rate`, formed only then) plus the applied `u'2`
    /// (`S2ᵀ` of the applied generalized force: the actuator model's estimate with the lag
    /// model on, the commands otherwise) plus the estimate.
    pub fn record_command(&mut self, p: &RobustParams, thrust: f64, torque: &V3, tau: &V7, s2: &M13x3, free_rate: impl FnOnce() -> V3) {
        self.pending_command = [thrust, torque[0], torque[1], torque[2]];
        if p.observer_gain > 0.0 {
            let pending = self.pending_command;
            let applied = if p.lag_time_constant > 0.0 { self.applied.unwrap_or(pending) } else { pending };
            let mut f = V13::zeros();
            f[2] = applied[0];
            f[3] = applied[1];
            f[4] = applied[2];
            f[5] = applied[3];
            f.fixed_rows_mut::<7>(6).copy_from(tau);
            let u2_applied = s2.tr_mul(&f);
            self.pending_rate = free_rate() + u2_applied + self.estimate;
        }
    }

    /// The inverse of the discrete lag: the command that brings the applied value to `u` in
    /// one sample of length `h`.
    pub fn invert(&self, p: &RobustParams, h: f64, u: [f64; 4]) -> [f64; 4] {
        match self.applied {
            Some(a) if p.lag_time_constant > 0.0 => {
                let alpha = 1.0 - (-h / p.lag_time_constant).exp();
                std::array::from_fn(|k| a[k] + (u[k] - a[k]) / alpha)
            }
            _ => u,
        }
    }
}
