//! The closed-loop error dynamics (23) of the paper on the nominal plant: the law evaluated
//! continuously (inside every RK4 stage at 1 ms, no saturation, no sampling), the logged
//! errors differentiated numerically.

mod common;

use common::*;
use dynamics::*;
use fmu_controller::law::{ControlOutput, ControllerParams, TaskMatrices};
use fmu_controller::types::*;

struct Log {
    w_err: V3,
    e_r: V3,
    y_err: V7,
    z_err: V7,
    lambda_z: M7,
    gamma_z: M7,
    /// |ω̇_b(plant) − ω̇_b(commanded)|
    accel_mismatch: f64,
}

fn lambda_gamma_z(o: &TaskMatrices) -> (M7, M7) {
    let ji = o.j3.try_inverse().unwrap();
    let lz = ji.transpose() * o.lambda33 * ji;
    let gz = ji.transpose() * (o.gamma33 - o.lambda33 * ji * o.dj3) * ji;
    (lz, gz)
}

#[test]
fn closed_loop_errors_follow_the_error_dynamics_23() {
    let params = ControllerParams { saturate: false, ..Default::default() };
    let (kz, ky, lbar, kr, kw) = (params.task.kz, params.task.ky, params.attitude.lambda_bar, params.attitude.k_r, params.attitude.k_w);
    let mut ctl = controller(params);
    let model = ctl.model.clone();
    let mut data = AerialManipulatorData::new(&model);
    let h = 1e-3;
    let mut x = hover();
    let mut log = Vec::new();
    let gen = |o: &ControlOutput| {
        let mut tau = o.generalized;
        tau[0] = 0.0;
        tau[1] = 0.0;
        tau
    };
    for k in 0..20_000 {
        let t = k as f64 * h;
        let o = ctl.evaluate(t, &x).unwrap();
        let a = aba(&model, &mut data, &x, &gen(&o), &[]).unwrap();
        let mismatch = (a.fixed_rows::<3>(3) - o.attitude.w_b_dot_cmd).norm();
        let (lambda_z, gamma_z) = lambda_gamma_z(&ctl.task_matrices(&x).unwrap());
        log.push(Log {
            w_err: o.attitude.w_err,
            e_r: o.attitude.e_r,
            y_err: o.task.y_err,
            z_err: o.task.z_err,
            lambda_z,
            gamma_z,
            accel_mismatch: mismatch,
        });
        let times = [t, t + h / 2.0, t + h / 2.0, t + h];
        let mut stage = 0;
        x = rk4_step(&x, h, |s| {
            let o = ctl.evaluate(times[stage], s).map_err(|_| ())?;
            stage += 1;
            aba(&model, &mut data, s, &gen(&o), &[]).map_err(|_| ())
        })
        .unwrap();
    }
    // residuals (absolute), and the peak size of the terms they balance
    let (mut rc, mut rd, mut re, mut acc): (f64, f64, f64, f64) = (0.0, 0.0, 0.0, 0.0);
    let (mut peak_c, mut peak_d, mut peak_e): (f64, f64, f64) = (0.0, 0.0, 0.0);
    // fourth-order central differences
    let d4 = |f: &dyn Fn(&Log) -> V7, k: usize| (f(&log[k - 2]) - f(&log[k + 2]) + (f(&log[k + 1]) - f(&log[k - 1])) * 8.0) / (12.0 * h);
    let d4w = |k: usize| (log[k - 2].w_err - log[k + 2].w_err + (log[k + 1].w_err - log[k - 1].w_err) * 8.0) / (12.0 * h);
    for k in 100..log.len() - 2 {
        let b = &log[k];
        acc = acc.max(b.accel_mismatch);
        // (23c) Λ̄2 dω̃/dt + k_ω ω̃ + k_R e_R = 0
        let dw = d4w(k);
        let scale = (lbar * dw).norm() + (b.w_err * kw).norm() + (b.e_r * kr).norm();
        rc = rc.max((lbar * dw + b.w_err * kw + b.e_r * kr).norm());
        peak_c = peak_c.max(scale);
        // (23d) dỹ/dt + K_y ỹ = z̃, position and q3 rows
        let dy = d4(&|l: &Log| l.y_err, k);
        let res = dy + ky.component_mul(&b.y_err) - b.z_err;
        let sc = dy.norm() + ky.component_mul(&b.y_err).norm() + b.z_err.norm();
        rd = rd.max(res.fixed_rows::<3>(0).norm().max(res[6].abs()));
        peak_d = peak_d.max(sc);
        // (23e) Λ_z dz̃/dt + (Γ_z + K_z) z̃ = 0
        let dz = d4(&|l: &Log| l.z_err, k);
        let r = b.lambda_z * dz + (b.gamma_z + kz) * b.z_err;
        let sc = (b.lambda_z * dz).norm() + ((b.gamma_z + kz) * b.z_err).norm();
        re = re.max(r.norm());
        peak_e = peak_e.max(sc);
    }
    let (rc, rd, re) = (rc / peak_c, rd / peak_d, re / peak_e);
    eprintln!(
        "t in [0.1, 20] s: max residual / peak term (23c) {rc:.2e}, (23d) {rd:.2e}, (23e) {re:.2e}; \
         |ω̇_b(plant) - ω̇_b(law)| <= {acc:.2e} rad/s^2"
    );
    // The law inverts the model exactly: the plant's base acceleration is the commanded one.
    assert!(acc < 1e-8, "{acc:e}");
    // What is left is the O(h⁴) error of 1 ms differences (and rounding once the
    // errors have converged): far below the size of the terms (23) balances.
    assert!(rc < 1e-6 && rd < 1e-6 && re < 1e-6, "{rc:e} {rd:e} {re:e}");
}
