//! The FMI layer's test model, packaged like the real FMUs, loaded and stepped by an
//! independent importer (the `fmi` crate, rust-fmi) and compared with the exact solution.

use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common};
use fmi::traits::FmiImport;

fn lag_fmu() -> std::path::PathBuf {
    static FMU: std::sync::OnceLock<std::path::PathBuf> = std::sync::OnceLock::new();
    FMU.get_or_init(|| fmu_packager::package(fmu_packager::spec("FirstOrderLag").unwrap(), None).expect("packaging the lag FMU")).clone()
}

#[test]
fn rust_fmi_importer_steps_the_lag_to_the_analytic_solution() {
    let path = lag_fmu();
    let import: Fmi2Import = fmi::import::from_path(&path).expect("fmi crate imports the FMU");
    let md = import.model_description();
    let vr = |n: &str| md.model_variable_by_name(n).unwrap().value_reference;
    let (u, tc, y0, y, e) = (vr("u"), vr("T"), vr("y0"), vr("y"), vr("e"));
    let mut inst = import.instantiate_cs("lag", false, true).expect("instantiate");
    inst.setup_experiment(None, 0.0, Some(2.0)).unwrap();
    inst.enter_initialization_mode().unwrap();
    let (t_c, y_init, u_val) = (0.25, 0.5, 2.0);
    inst.set_real(&[tc, y0], &[t_c, y_init]).unwrap();
    inst.exit_initialization_mode().unwrap();
    inst.set_real(&[u], &[u_val]).unwrap();
    let h = 0.01;
    let mut worst: f64 = 0.0;
    for k in 0..200 {
        let t = k as f64 * h;
        // direct feedthrough: e reflects the input set at t, before the step
        let mut out = [0.0; 2];
        inst.get_real(&[y, e], &mut out).unwrap();
        assert!((out[1] - (u_val - out[0])).abs() < 1e-15);
        inst.do_step(t, h, true).unwrap();
        inst.get_real(&[y], &mut out[..1]).unwrap();
        let exact = u_val + (y_init - u_val) * (-(t + h) / t_c).exp();
        worst = worst.max((out[0] - exact).abs());
    }
    assert!(worst < 1e-13, "lag deviates from the analytic solution by {worst:e}");
    // past the stop time is refused
    assert!(inst.do_step(2.0, h, true).is_err());
}

#[test]
fn fmi_states_round_trip_through_the_rust_importer() {
    let path = lag_fmu();
    let import: Fmi2Import = fmi::import::from_path(&path).unwrap();
    let md = import.model_description();
    let (u, y) = (md.model_variable_by_name("u").unwrap().value_reference, md.model_variable_by_name("y").unwrap().value_reference);
    let mut inst = import.instantiate_cs("lag-state", false, true).unwrap();
    inst.setup_experiment(None, 0.0, None).unwrap();
    inst.enter_initialization_mode().unwrap();
    inst.exit_initialization_mode().unwrap();
    inst.set_real(&[u], &[1.0]).unwrap();
    inst.do_step(0.0, 0.1, true).unwrap();
    let s = inst.get_fmu_state().unwrap();
    let bytes = inst.serialize_fmu_state(&s).unwrap();
    let mut a = [0.0];
    for k in 1..5 {
        inst.do_step(k as f64 * 0.1, 0.1, true).unwrap();
    }
    inst.get_real(&[y], &mut a).unwrap();
    let s2 = inst.deserialize_fmu_state(&bytes).unwrap();
    fmi::traits::FmiStatus::ok(inst.set_fmu_state(&s2)).expect("set FMU state");
    let mut b = [0.0];
    for k in 1..5 {
        inst.do_step(k as f64 * 0.1, 0.1, true).unwrap();
    }
    inst.get_real(&[y], &mut b).unwrap();
    assert_eq!(a[0].to_bits(), b[0].to_bits(), "rollback must continue bit-identically");
}
