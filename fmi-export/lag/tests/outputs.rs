//! The FMI layer lets no output leave the FMU non-finite with fmi2OK, whatever the model
//! computes: here `ky = k y` overflows (or a test hook makes it NaN), and the call fails
//! naming the output.

use fmi_export::{Context, Instance, Logger};
use lag_fmu::{vrs, Lag};

#[test]
fn a_non_finite_output_fails_the_call_naming_it() {
    let r = vrs();
    let ctx = Context { instance_name: "overflow".into(), resources: None };
    let mut i = Instance::<Lag>::new(Logger::silent("overflow"), ctx).unwrap();
    i.setup_experiment(None, 0.0, None).unwrap();
    i.enter_initialization_mode().unwrap();
    i.set_real(&[r.k, r.t], &[10.0, 1e-3]).unwrap();
    i.exit_initialization_mode().unwrap();
    i.set_real(&[r.u], &[1e308]).unwrap();
    let e = i.do_step(0.0, 0.1).unwrap_err();
    assert_eq!(e, "fmi2DoStep: output 'ky' = inf is not finite");
    // finite values pass
    let mut j = Instance::<Lag>::new(Logger::silent("fine"), Context { instance_name: "fine".into(), resources: None }).unwrap();
    j.setup_experiment(None, 0.0, None).unwrap();
    j.enter_initialization_mode().unwrap();
    j.exit_initialization_mode().unwrap();
    j.set_real(&[r.u], &[1e300]).unwrap();
    j.do_step(0.0, 0.1).unwrap();
}

/// The outputs `fmi2ExitInitializationMode` writes are checked like every other hook's (the
/// plant's `energy` once left it as inf with fmi2OK): the test hook makes `ky` NaN there
/// (k and y0 have ranges that keep `k y0` finite).
#[test]
fn a_non_finite_output_of_the_initialization_fails_it_naming_it() {
    let r = vrs();
    let ctx = Context { instance_name: "init".into(), resources: None };
    let mut i = Instance::<Lag>::new(Logger::silent("init"), ctx).unwrap();
    i.setup_experiment(None, 0.0, None).unwrap();
    i.enter_initialization_mode().unwrap();
    i.set_boolean(&[r.nan_output], &[true]).unwrap();
    let e = i.exit_initialization_mode().unwrap_err();
    assert_eq!(e, "fmi2ExitInitializationMode: output 'ky' = NaN is not finite");
}
