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
        assert!(e.contains(&format!("value {x} for '{name}' is outside [")), "{e}");
        // at the limit: exit initialization gives finite outputs or a clear error
        let lim = if x < 0.0 { -1e3 } else { 1e3 };
        i.set_real(&[vr], &[lim]).unwrap();
        match i.exit_initialization_mode() {
            Ok(_) => {
                let reals: Vec<u32> =
                    <PlantFmu as FmuModel>::description().table.vars.iter().filter(|v| v.ty == VarType::Real).map(|v| v.vr).collect();
                let mut out = vec![0.0; reals.len()];
                i.get_real(&reals, &mut out).unwrap();
                assert!(out.iter().all(|x| x.is_finite()), "{name} = {lim}: a Real is not finite");
            }
            Err(e) => assert!(e.contains("not finite") || e.contains("parameter"), "{e}"),
        }
    }
}
