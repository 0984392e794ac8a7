//! Hostile but legal input gets finite outputs or an error naming the variable, value and
//! limit: a singular J3 reports a finite condition number, an extreme lag time constant is
//! refused, and (in the FMI layer) no output leaves the FMU non-finite with fmi2OK.

use fmi_export::{Context, Instance, Logger};
use fmu_controller::{vrs, ControllerFmu};

fn instance(reals: &[(u32, f64)]) -> Result<Instance<ControllerFmu>, String> {
    let ctx = Context { instance_name: "hostile".into(), resources: None };
    let mut i = Instance::<ControllerFmu>::new(Logger::silent("hostile"), ctx).unwrap();
    i.setup_experiment(None, 0.0, None).unwrap();
    i.enter_initialization_mode().unwrap();
    for &(vr, x) in reals {
        i.set_real(&[vr], &[x])?;
    }
    i.exit_initialization_mode()?;
    Ok(i)
}

#[test]
fn a_singular_j3_reports_a_finite_condition_number() {
    let r = vrs();
    let mut ctl = instance(&[]).unwrap();
    ctl.set_real(&(r.state.q..r.state.q + 7).collect::<Vec<_>>(), &[0.0; 7]).unwrap();
    for k in 0..3 {
        let mut cond = [0.0];
        ctl.get_real(&[r.j3_cond], &mut cond).unwrap();
        let mut singular = [false];
        ctl.get_boolean(&[r.flag_singular], &mut singular).unwrap();
        assert!(cond[0].is_finite() && cond[0] > 1e4 && singular[0], "step {k}: J3.cond = {}", cond[0]);
        ctl.do_step(k as f64 * 1e-3, 1e-3).unwrap();
    }
}

#[test]
fn an_extreme_lag_time_constant_is_refused_naming_it() {
    let r = vrs();
    // its range is [0, 100] s; relative to the step it is bounded by 1e6 x robust.sampleTime
    let e = instance(&[(r.robust_lag, 1e14)]).err().expect("refused");
    assert!(e.contains("value 100000000000000 for 'robust.lagTimeConstant' is outside [0, 100]"), "{e}");
    let e = instance(&[(r.robust_sample_time, 1e-7), (r.robust_lag, 100.0)]).err().expect("refused");
    assert!(e.contains("robust.lagTimeConstant = 100 s") && e.contains("robust.sampleTime"), "{e}");
    // at the bound it runs, every output finite
    let mut ctl = instance(&[(r.robust_lag, 100.0)]).unwrap();
    for k in 0..5 {
        let mut out = [0.0; 11];
        ctl.get_real(&r.commands.all(), &mut out).unwrap();
        assert!(out.iter().all(|x| x.is_finite()));
        ctl.do_step(k as f64 * 1e-3, 1e-3).unwrap();
    }
}
