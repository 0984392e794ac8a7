//! One 1 ms fmi2DoStep of the plant (RK4: four ABA evaluations, then all outputs), through
//! the same generic entry point the C export calls.

use criterion::{criterion_group, criterion_main, Criterion};
use fmi_export::{api, Context, FmuModel, Instance, Logger};
use fmu_plant::PlantFmu;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let ctx = Context { instance_name: "bench".into(), resources: None };
    let mut inst = Box::new(Instance::<PlantFmu>::new(Logger::silent("bench"), ctx).unwrap());
    inst.setup_experiment(None, 0.0, None).unwrap();
    inst.enter_initialization_mode().unwrap();
    let r = fmu_plant::vrs();
    // free flight without gravity from a tumbling state: bounded (energy is conserved) over
    // the millions of iterations criterion runs, and no small-angle shortcuts
    inst.set_real(&[r.robot.gravity, r.base0_omega, r.base0_omega + 1, r.base0_omega + 2, r.qd0], &[0.0, 0.3, -0.2, 0.5, 0.4]).unwrap();
    inst.exit_initialization_mode().unwrap();
    let _ = PlantFmu::description();
    let comp = Box::into_raw(inst) as *mut std::ffi::c_void;
    let mut t = 0.0;
    c.bench_function("plant fmi2DoStep 1 ms (RK4, 4 x ABA, outputs)", |b| {
        b.iter(|| {
            // SAFETY: `comp` is a live Instance<PlantFmu>.
            let s = unsafe { api::do_step::<PlantFmu>(comp, black_box(t), 1e-3, 1) };
            assert!(s <= 1);
            t += 1e-3;
        })
    });
    // SAFETY: created above, freed once.
    unsafe { api::free_instance::<PlantFmu>(comp) };
}

criterion_group!(benches, bench);
criterion_main!(benches);
