//! The packaged controller FMU, loaded by an independent importer (rust-fmi), gives the
//! library's outputs for the same inputs and time, with direct feedthrough.

use dynamics::spatial::{Mat3, Vec3};
use dynamics::*;
use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common};
use fmi::traits::FmiImport;
use fmu_controller::law::{Controller, ControllerParams};
use nalgebra::SVector;

fn names(base: &str, n: usize) -> Vec<String> {
    (1..=n).map(|k| format!("{base}[{k}]")).collect()
}

#[test]
fn controller_fmu_outputs_equal_the_library() {
    let path = fmu_packager::package(fmu_packager::spec("AerialManipulatorController").unwrap(), None).unwrap();
    let import: Fmi2Import = fmi::import::from_path(&path).unwrap();
    let md = import.model_description();
    let vr = |n: &str| md.model_variable_by_name(n).unwrap_or_else(|_| panic!("no variable {n}")).value_reference;
    let vrs = |ns: &[String]| ns.iter().map(|n| vr(n)).collect::<Vec<_>>();
    // the names from the one declaration of the interface; their value references from the
    // packaged modelDescription, as the independent importer reads it
    let table = &<fmu_controller::ControllerFmu as fmi_export::FmuModel>::description().table;
    let named = |refs: Vec<u32>| refs.into_iter().map(|r| table.get(r).unwrap().name.clone()).collect::<Vec<_>>();
    let c = fmu_controller::vrs();
    let in_vrs = vrs(&named(c.state.all()));
    let out_vrs: Vec<u32> = [vrs(&named(c.commands.all())), vrs(&names("err.y", 7)), vec![vr("J3.cond")]].concat();
    let mut inst = import.instantiate_cs("ctl", false, true).unwrap();
    inst.setup_experiment(None, 0.0, None).unwrap();
    inst.enter_initialization_mode().unwrap();
    inst.exit_initialization_mode().unwrap();
    let mut lib = Controller::new(AerialManipulator::bundled(DEFAULT_ARMATURE).unwrap(), ControllerParams::default()).unwrap();
    let mut worst: f64 = 0.0;
    for k in 0..50 {
        let t = k as f64 * 0.01;
        let s = (k as f64 * 0.37).sin();
        let x: AerialManipulatorState = State {
            p: Vec3::new(0.3 + 0.01 * s, -0.52, 2.02),
            r: dynamics::lie::so3_exp_and_v(&Vec3::new(0.05 * s, -0.02, 0.3 * s)).0 * Mat3::identity(),
            q: SVector::from(scenario::hover_q()) + SVector::repeat(0.05 * s),
            v: SVector::from_fn(|i, _| 0.1 * ((i + k) as f64).cos()),
        };
        let rm: Mat3 = x.r.transpose(); // row-major R[i,j]
        let parts: [&[f64]; 5] = [x.p.as_slice(), rm.as_slice(), &x.v.as_slice()[..6], x.q.as_slice(), &x.v.as_slice()[6..]];
        let inputs: Vec<f64> = parts.concat();
        inst.set_real(&in_vrs, &inputs).unwrap();
        // direct feedthrough: read the outputs for these inputs at t, before stepping
        let mut out = vec![0.0; out_vrs.len()];
        inst.get_real(&out_vrs, &mut out).unwrap();
        let o = lib.evaluate(t, &x).unwrap();
        let parts: [&[f64]; 5] = [&[o.thrust], o.torque.as_slice(), o.tau.as_slice(), o.task.y_err.as_slice(), &[o.task.cond_j3]];
        let expect: Vec<f64> = parts.concat();
        for (a, b) in out.iter().zip(&expect) {
            worst = worst.max((a - b).abs() / b.abs().max(1.0));
        }
        inst.do_step(t, 0.01, true).unwrap();
    }
    assert!(worst <= 1e-12, "FMU and library differ by {worst:e}");
}
