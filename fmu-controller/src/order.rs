//! Which interval a master applies the outputs to (`sampling.detectOrder`), told from the
//! measurements: the residual of each of the first [`ORDER_SAMPLES`] predictions regressed
//! on what the command change since it explains.

use crate::sampling::Prediction;
use crate::types::*;
use crate::ControllerFmu;
use fmi_export::{Logger, Values};

/// The regression so far, and the decision.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct OrderDetector {
    /// Σ rᵀg and Σ gᵀg, `r` the residual, `g = M⁻¹ Δu` the acceleration of the command change.
    pub(crate) rg: f64,
    pub(crate) gg: f64,
    pub(crate) samples: u32,
    /// Decided: the outputs act over the step *before* the read (Gauss-Seidel, controller
    /// first): predicting would lead by a step, so the law is evaluated at the inputs' time.
    pub(crate) gauss_seidel: Option<bool>,
}

/// Samples before the order is decided (the first 20 ms at 1 ms).
const ORDER_SAMPLES: u32 = 20;

impl OrderDetector {
    pub(crate) fn coefficient(&self) -> f64 {
        if self.gg > 0.0 {
            self.rg / self.gg
        } else {
            0.0
        }
    }
}

impl ControllerFmu {
    /// One sample of the order detector (`sampling.detectOrder`): with the residual `r` of
    /// prediction `p` (which assumed the command held before its read) and the command the
    /// read produced, `g = M⁻¹ (u_new − u_assumed)` is what `r` would be if the master had
    /// applied the new command over the interval already (Gauss-Seidel, controller first).
    /// The regression coefficient of `r` on `g` is ≈ 1 then and ≈ 0 for a Jacobi master.
    pub(crate) fn detect_order(&mut self, v: &Values, p: &Prediction, r: &V13, log: &Logger) {
        let Some(ctl) = self.ctl.as_ref() else { return };
        if !ctl.params.detect_order || self.s.order.gauss_seidel.is_some() {
            return;
        }
        let mut du = self.issued(v).generalized() - p.command;
        // through the actuator model, a command change acts on thrust and body torques only
        // by the lag's mean response over the interval
        let lag = ctl.params.robust.lag_time_constant;
        if lag > 0.0 && ctl.robust.applied.is_some() {
            let phi = 1.0 - lag / p.dt * (1.0 - (-p.dt / lag).exp());
            for k in 2..6 {
                du[k] *= phi;
            }
        }
        let Some(chol) = ctl.data().m.cholesky() else { return };
        let g = chol.solve(&du);
        let (rg, gg) = (r.dot(&g), g.dot(&g));
        if !(rg.is_finite() && gg.is_finite()) {
            return;
        }
        let order = &mut self.s.order;
        order.rg += rg;
        order.gg += gg;
        order.samples += 1;
        if order.samples >= ORDER_SAMPLES && order.gg > 0.0 {
            let beta = order.coefficient();
            let gs = beta > 0.5;
            order.gauss_seidel = Some(gs);
            log.info_with(|| {
                if gs {
                    format!(
                        "the outputs act over the step before they are read (a Gauss-Seidel master, controller first: \
                         regression coefficient {beta:.3}): no prediction, the law is evaluated at the inputs' time"
                    )
                } else {
                    format!(
                        "the outputs act over the step after they are read (a Jacobi master: regression coefficient {beta:.3}): predicting"
                    )
                }
            });
        }
    }
}
