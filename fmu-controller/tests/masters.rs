//! The closed loop is the same whichever way a master orders its calls: FMI 2.0-conforming
//! Gauss-Seidel with `sampling.predict = false`, and Jacobi (exchange after every FMU
//! stepped) with the default prediction, reproduce the feedthrough loop.

mod common;
use common::{Loop, Master};

const H: f64 = 1e-3;
const STEPS: usize = 1500;

fn max_diff(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    a.iter().zip(b).flat_map(|(x, y)| (0..3).map(move |k| (x[k] - y[k]).abs())).fold(0.0, f64::max)
}

fn run(master: Master, predict: bool) -> Vec<[f64; 3]> {
    Loop::new(master, predict, H).run(STEPS)
}

#[test]
fn gauss_seidel_without_prediction_is_the_feedthrough_loop() {
    let ft = run(Master::Feedthrough, true);
    let gs = run(Master::GaussSeidel, false);
    let d = max_diff(&ft, &gs);
    assert!(d <= 1e-13, "conforming Gauss-Seidel differs from feedthrough by {d:e} m");
}

#[test]
fn jacobi_with_prediction_is_the_feedthrough_loop() {
    let ft = run(Master::Feedthrough, true);
    let jac = run(Master::Jacobi, true);
    let d = max_diff(&ft, &jac);
    assert!(d <= 1e-11, "Jacobi with prediction differs from feedthrough by {d:e} m");
    // without the prediction, the one-step transport delay shows
    let delayed = run(Master::Jacobi, false);
    let dd = max_diff(&ft, &delayed);
    assert!(dd > 1e-5, "Jacobi without prediction differs from feedthrough by only {dd:e} m");
}

#[test]
fn gauss_seidel_with_prediction_leads_by_a_step() {
    // predicting in a master that applies the outputs over the step just taken acts one
    // step early: sampling.predict = false is the setting for such masters
    let ft = run(Master::Feedthrough, true);
    let gs = run(Master::GaussSeidel, true);
    assert!(max_diff(&ft, &gs) > 1e-5);
}
