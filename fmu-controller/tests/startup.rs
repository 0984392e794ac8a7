//! Start-up: inputs that are all zero (connections a master zero-initialises before its
//! first exchange, as FMPy's simulate_ssp does) are answered with the start state for at
//! most `startup.holdSteps` steps, flagged and warned; anything else invalid is an error
//! that names the variable.

use fmi_export::{Context, Instance, Logger};
use fmu_controller::{vrs, ControllerFmu};

const H: f64 = 1e-3;

fn initialized(hold: Option<i32>) -> Instance<ControllerFmu> {
    let ctx = Context { instance_name: "startup".into(), resources: None };
    let mut i = Instance::<ControllerFmu>::new(Logger::silent("startup"), ctx).unwrap();
    i.setup_experiment(None, 0.0, None).unwrap();
    i.enter_initialization_mode().unwrap();
    if let Some(h) = hold {
        i.set_integer(&[vrs().hold_steps], &[h]).unwrap();
    }
    i.exit_initialization_mode().unwrap();
    i
}

fn inputs() -> Vec<u32> {
    vrs().state.all()
}

fn commands() -> Vec<u32> {
    vrs().commands.all()
}

fn get(i: &mut Instance<ControllerFmu>, vrs: &[u32]) -> Result<Vec<f64>, String> {
    let mut out = vec![0.0; vrs.len()];
    i.get_real(vrs, &mut out).map(|_| out)
}

fn hold_flag(i: &mut Instance<ControllerFmu>) -> bool {
    let mut b = [false];
    i.get_boolean(&[vrs().flag_startup_hold], &mut b).unwrap();
    b[0]
}

#[test]
fn zero_inputs_before_the_first_exchange_are_held_then_released() {
    let mut ctl = initialized(None);
    let mut reference = initialized(None);
    let start_values: Vec<f64> = get(&mut reference, &inputs()).unwrap();
    // the master zero-initialises the connections and steps (simulate_ssp)
    ctl.set_real(&inputs(), &vec![0.0; 32]).unwrap();
    ctl.do_step(0.0, H).unwrap();
    reference.do_step(0.0, H).unwrap();
    let status = ctl.get_real(&commands(), &mut [0.0; 11]).unwrap();
    assert_eq!(status, fmi_export::fmi_sys::fmi2::fmi2Status_fmi2Warning, "the hold is warned");
    assert!(hold_flag(&mut ctl));
    // the start state stood in: the same commands as a controller that saw the start state
    assert_eq!(get(&mut ctl, &commands()).unwrap(), get(&mut reference, &commands()).unwrap());
    // the first real exchange ends it
    ctl.set_real(&inputs(), &start_values).unwrap();
    ctl.do_step(H, H).unwrap();
    assert!(get(&mut ctl, &commands()).unwrap()[0] > 400.0);
    assert!(!hold_flag(&mut ctl));
    // afterwards zeros are an error, naming the variable
    ctl.set_real(&inputs(), &vec![0.0; 32]).unwrap();
    ctl.do_step(2.0 * H, H).unwrap();
    let e = get(&mut ctl, &commands()).unwrap_err();
    assert!(e.contains("base.R") && !e.contains("stands in"), "{e}");
}

#[test]
fn the_hold_is_bounded() {
    let mut ctl = initialized(Some(2));
    ctl.set_real(&inputs(), &vec![0.0; 32]).unwrap();
    for k in 0..2 {
        ctl.do_step(k as f64 * H, H).unwrap();
        get(&mut ctl, &commands()).unwrap();
    }
    ctl.do_step(2.0 * H, H).unwrap();
    let e = get(&mut ctl, &commands()).unwrap_err();
    assert!(e.contains("base.R") && e.contains("startup.holdSteps = 2"), "{e}");
}

#[test]
fn without_a_hold_zeros_are_an_error_naming_the_variable() {
    let mut ctl = initialized(Some(0));
    ctl.set_real(&inputs(), &vec![0.0; 32]).unwrap();
    ctl.do_step(0.0, H).unwrap();
    let e = get(&mut ctl, &commands()).unwrap_err();
    assert!(e.contains("input base.R is not a rotation matrix"), "{e}");
}

#[test]
fn other_invalid_inputs_are_an_error_at_once() {
    let mut ctl = initialized(None);
    ctl.set_real(&[vrs().state.base_r], &[2.0]).unwrap();
    let e = get(&mut ctl, &commands()).unwrap_err();
    assert!(e.contains("input base.R is not a rotation matrix"), "{e}");
}
