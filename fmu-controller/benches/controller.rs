//! One evaluation of the control law (dynamics quantities, decoupling, the three loops,
//! assembly) at a state of the nominal closed loop, and the same through the FMI layer.

use criterion::{criterion_group, criterion_main, Criterion};
use dynamics::spatial::{Mat3, Vec3};
use dynamics::*;
use fmu_controller::law::{Controller, ControllerParams};
use nalgebra::SVector;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let model = AerialManipulator::bundled(DEFAULT_ARMATURE).unwrap();
    let mut ctl = Controller::new(model, ControllerParams::default()).unwrap();
    let x = State {
        p: Vec3::from(scenario::HOVER_BASE_POSITION),
        r: dynamics::lie::so3_exp_and_v(&Vec3::new(0.02, -0.03, 0.4)).0 * Mat3::identity(),
        q: SVector::from(scenario::hover_q()),
        v: SVector::from_fn(|i, _| 0.05 * (i as f64 + 1.0).sin()),
    };
    c.bench_function("control law evaluation", |b| b.iter(|| ctl.evaluate(black_box(3.7), black_box(&x)).unwrap()));
    let mut g = c.benchmark_group("control law parts");
    let model = ctl.model.clone();
    let mut data = AerialManipulatorData::new(&model);
    g.bench_function("dynamics quantities (fk, crba, coriolis, com, ee)", |b| {
        b.iter(|| {
            forward_kinematics(&model, &mut data, black_box(&x));
            crba(&model, &mut data);
            coriolis(&model, &mut data);
            center_of_mass(&model, &mut data);
            ee_jacobian(&model, &mut data);
        })
    });
    g.bench_function("decouple only (dense, diagnostics)", |b| b.iter(|| fmu_controller::decoupling::decouple(&model, black_box(&data)).unwrap()));
    g.bench_function("decouple_lite (what the law uses)", |b| {
        b.iter(|| fmu_controller::decoupling::decouple_lite(&model, black_box(&data)).unwrap())
    });
    let rp = fmu_controller::reference::ReferenceParams::default();
    g.bench_function("reference (27)-(33)", |b| b.iter(|| rp.eval(black_box(3.7))));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
