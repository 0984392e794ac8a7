//! Target `urdf`: the URDF parser and robot builder (`dynamics::urdf`, the plant's
//! `robot.urdf` and the bundled file), the input as the file's text.
//!
//! Rules: no panic; a model it accepts is one the dynamics can run: at a fixed state, the
//! mass matrix (CRBA) finite and symmetric, RNEA equal to M a + C v + g (a second
//! algorithm), and the articulated-body forward dynamics (ABA) finite and inverted by RNEA
//! (or a clear "singular" error), all to rounding relative to the terms' size.

use dynamics::*;
use nalgebra::SVector;

type Nv = SVector<f64, 13>;

pub fn check(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    let armature = SVector::<f64, LWR_JOINTS>::repeat(DEFAULT_ARMATURE);
    let Ok(model) = AerialManipulator::from_urdf_str(&text, EE_FRAME, &armature) else { return };
    let mut d = AerialManipulatorData::new(&model);
    let mut x = AerialManipulatorState::zero();
    x.q = SVector::from_fn(|k, _| 0.3 + 0.1 * k as f64);
    x.v = Nv::from_fn(|k, _| 0.2 - 0.03 * k as f64);
    let a = Nv::from_fn(|k, _| 1.0 - 0.15 * k as f64);
    forward_kinematics(&model, &mut d, &x);
    crba(&model, &mut d);
    coriolis(&model, &mut d);
    gravity(&model, &mut d);
    assert!(d.m.iter().all(|v| v.is_finite()), "accepted a model whose mass matrix is not finite: {}", d.m);
    assert!((d.m - d.m.transpose()).norm() <= 1e-12 * d.m.norm(), "mass matrix not symmetric");
    let mut tau = Nv::zeros();
    rnea(&model, &mut d, &a, &mut tau);
    let terms = d.m * a + d.c * x.v + d.g;
    let scale = (d.m.norm() * a.norm() + (d.c * x.v).norm() + d.g.norm()).max(f64::MIN_POSITIVE);
    assert!(tau.iter().all(|v| v.is_finite()), "RNEA not finite: {tau}");
    assert!((tau - terms).norm() <= 1e-9 * scale, "RNEA {tau} differs from M a + C v + g {terms}");
    // (an Err is a singular articulated inertia, reported as such)
    if let Ok(back) = forward_dynamics(&model, &mut d, &x, &tau, &[]) {
        assert!(back.iter().all(|v| v.is_finite()), "ABA not finite: {back}");
        let mut again = Nv::zeros();
        rnea(&model, &mut d, &back, &mut again);
        assert!((again - tau).norm() <= 1e-8 * scale.max(d.m.norm() * back.norm()), "RNEA(ABA(tau)) = {again}, tau = {tau}");
    }
}
