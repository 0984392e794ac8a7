//! Extreme but finite initial states are refused when set, naming the variable, the value and
//! the limit; none reaches the outputs as Inf or NaN.

use fmi_export::model_description::VarType;
use fmi_export::{Context, FmuModel, Instance, Logger};
use fmu_plant::{vrs, PlantFmu};

#[test]
fn extreme_initial_states_are_refused_with_their_limits() {
    let r = vrs();
    for (vr, x, name) in [
        (r.base0_velocity, -1e308, "base0.velocity[1]"),
        (r.base0_position + 2, 1e308, "base0.position[3]"),
        (r.base0_omega, 1e154, "base0.omega[1]"),
        (r.qd0 + 6, 1e10, "qd0[7]"),
    ] {
        let ctx = Context { instance_name: "hostile".into(), resources: None };
        let mut i = Instance::<PlantFmu>::new(Logger::silent("hostile"), ctx).unwrap();
        i.setup_experiment(None, 0.0, None).unwrap();
        i.enter_initialization_mode().unwrap();
        let e = i.set_real(&[vr], &[x]).unwrap_err();
        // (large and tiny numbers in exponent form: 1e308, not its 309 digits)
        let shown = if x.abs() >= 1e15 { format!("{x:e}") } else { format!("{x}") };
        assert!(e.contains(&format!("value {shown} for '{name}' is outside [")), "{e}");
        // at the limit: initialization succeeds and every Real is finite
        let lim = if x < 0.0 { -1e3 } else { 1e3 };
        i.set_real(&[vr], &[lim]).unwrap();
        i.exit_initialization_mode().unwrap();
        let reals: Vec<u32> =
            <PlantFmu as FmuModel>::description().table.vars.iter().filter(|v| v.ty == VarType::Real).map(|v| v.vr).collect();
        let mut out = vec![0.0; reals.len()];
        i.get_real(&reals, &mut out).unwrap();
        assert!(out.iter().all(|x| x.is_finite()), "{name} = {lim}: a Real is not finite");
    }
}

#[test]
fn a_step_beyond_the_work_bound_is_discarded_naming_it() {
    let ctx = Context { instance_name: "long".into(), resources: None };
    let mut i = Instance::<PlantFmu>::new(Logger::silent("long"), ctx).unwrap();
    i.setup_experiment(None, 0.0, None).unwrap();
    i.enter_initialization_mode().unwrap();
    i.set_real(&[vrs().max_step], &[1e-9]).unwrap();
    i.exit_initialization_mode().unwrap();
    // 1e9 substeps: refused before computing any
    let status = i.do_step(0.0, 1.0).unwrap();
    assert_eq!(status, fmi_export::fmi_sys::fmi2::fmi2Status_fmi2Discard);
    assert_eq!(i.phase, fmi_export::Phase::StepFailed);
    assert_eq!(i.time, 0.0);
    // within the bound it steps
    let mut j = Instance::<PlantFmu>::new(Logger::silent("ok"), Context { instance_name: "ok".into(), resources: None }).unwrap();
    j.setup_experiment(None, 0.0, None).unwrap();
    j.enter_initialization_mode().unwrap();
    j.exit_initialization_mode().unwrap();
    assert_eq!(j.do_step(0.0, 1e-3).unwrap(), 0);
}

/// The case an outside fuzzer found: `g` = 1e308 with a tiny thrust limit gave `energy` = inf
/// with fmi2OK after initialization, and a step failing with the wrong cause. `g` now has a
/// physical range (refused at the set, naming it), and at the bound the plant initializes with
/// every Real finite and steps.
#[test]
fn absurd_gravity_is_refused_and_the_bound_steps() {
    let r = vrs();
    let new = || {
        let ctx = Context { instance_name: "g".into(), resources: None };
        let mut i = Instance::<PlantFmu>::new(Logger::silent("g"), ctx).unwrap();
        i.setup_experiment(None, 0.0, None).unwrap();
        i.enter_initialization_mode().unwrap();
        i
    };
    let mut i = new();
    let e = i.set_real(&[r.robot.gravity, r.limits.thrust_max], &[1e308, 1e-9]).unwrap_err();
    assert!(e.contains("value 1e308 for 'g' is outside [0, 100]"), "{e}");
    let mut i = new();
    i.set_real(&[r.robot.gravity, r.limits.thrust_max], &[fmu_common::GRAVITY_MAX, 1e-9]).unwrap();
    i.exit_initialization_mode().unwrap();
    let reals: Vec<u32> = <PlantFmu as FmuModel>::description().table.vars.iter().filter(|v| v.ty == VarType::Real).map(|v| v.vr).collect();
    let mut out = vec![0.0; reals.len()];
    i.get_real(&reals, &mut out).unwrap();
    assert!(out.iter().all(|x| x.is_finite()));
    assert_eq!(i.do_step(0.0, 1e-3).unwrap(), 0);
}
