//! The Lie-group RK4: fourth-order convergence on SE(3) × Rⁿ, and ABA = CRBA-based dynamics.

mod common;

use common::{random_state, Rng};
use dynamics::*;
use nalgebra::SVector;

fn model() -> AerialManipulator {
    AerialManipulator::bundled(DEFAULT_ARMATURE).unwrap()
}

#[test]
fn aba_equals_crba_cholesky_forward_dynamics() {
    let model = model();
    let mut data = AerialManipulatorData::new(&model);
    let mut rng = Rng::new(21);
    for _ in 0..100 {
        let x = random_state(&model, &mut rng);
        let tau = SVector::<f64, 13>::from_fn(|_, _| rng.uniform(-50.0, 50.0));
        let w = [Wrench { body: BodyRef::Link(6), point: rng.vec3(2.0), force: rng.vec3(40.0), moment: rng.vec3(10.0) }];
        let a = forward_dynamics(&model, &mut data, &x, &tau, &w).unwrap();
        let b = aba(&model, &mut data, &x, &tau, &[w[0].to_body_force()]).unwrap();
        assert!((a - b).norm() < 1e-11 * a.norm().max(1.0), "{:e}", (a - b).norm());
    }
}

/// Final state error against a reference computed with a 16× finer step.
fn error_at(h: f64, x0: &AerialManipulatorState, model: &AerialManipulator, reference: &AerialManipulatorState) -> f64 {
    let mut data = AerialManipulatorData::new(model);
    let tau = SVector::<f64, 13>::zeros();
    let n = (0.2 / h).round() as usize;
    let mut x = *x0;
    for _ in 0..n {
        x = rk4_step(&x, h, |s| aba(model, &mut data, s, &tau, &[])).unwrap();
    }
    (x.p - reference.p).norm() + (x.r - reference.r).norm() + (x.q - reference.q).norm() + (x.v - reference.v).norm()
}

#[test]
fn rk4_on_the_group_is_fourth_order() {
    let model = model();
    let mut rng = Rng::new(4);
    let mut x0 = random_state(&model, &mut rng);
    x0.v.fixed_rows_mut::<3>(3).copy_from(&spatial::Vec3::new(2.0, -3.0, 4.0)); // fast tumbling base
    let mut data = AerialManipulatorData::new(&model);
    let tau = SVector::<f64, 13>::zeros();
    let href = 0.2 / 4096.0;
    let mut xr = x0;
    for _ in 0..4096 {
        xr = rk4_step(&xr, href, |s| aba(&model, &mut data, s, &tau, &[])).unwrap();
    }
    let e1 = error_at(0.2 / 64.0, &x0, &model, &xr);
    let e2 = error_at(0.2 / 128.0, &x0, &model, &xr);
    let order = (e1 / e2).log2();
    eprintln!("RK4 errors {e1:.3e} -> {e2:.3e}: observed order {order:.2}");
    assert!(order > 3.7 && order < 4.5, "observed order {order}");
    assert!((xr.r.transpose() * xr.r - spatial::Mat3::identity()).norm() < 1e-12);
}
