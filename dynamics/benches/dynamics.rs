//! Medians of the 13-DoF quantities; compare with `tools/bench_pinocchio.py` (same states).

use criterion::{criterion_group, criterion_main, Criterion};
use dynamics::lie::so3_exp_and_v;
use dynamics::spatial::Vec3;
use dynamics::*;
use nalgebra::SVector;
use std::hint::black_box;

fn state() -> AerialManipulatorState {
    let (r, _) = so3_exp_and_v(&Vec3::new(0.3, -0.2, 0.5));
    let q = SVector::from_column_slice(&[-0.53, 0.22, 0.1, 1.79, 0.3, 1.97, 0.07]);
    let v = SVector::from_fn(|i, _| 0.1 * (i as f64 + 1.0).sin());
    State { p: Vec3::new(0.3, -0.5, 2.0), r, q, v }
}

fn bench(c: &mut Criterion) {
    let model = AerialManipulator::bundled(DEFAULT_ARMATURE).unwrap();
    let mut data = AerialManipulatorData::new(&model);
    let x = state();
    let tau = SVector::from_fn(|i, _| (i as f64).cos());
    let mut g = c.benchmark_group("dynamics-13dof");
    g.bench_function("forward_kinematics", |b| b.iter(|| forward_kinematics(&model, &mut data, black_box(&x))));
    g.bench_function("fk+crba (M)", |b| {
        b.iter(|| {
            forward_kinematics(&model, &mut data, black_box(&x));
            crba(&model, &mut data);
        })
    });
    g.bench_function("fk+coriolis (C)", |b| {
        b.iter(|| {
            forward_kinematics(&model, &mut data, black_box(&x));
            coriolis(&model, &mut data);
        })
    });
    g.bench_function("fk+gravity (g)", |b| {
        b.iter(|| {
            forward_kinematics(&model, &mut data, black_box(&x));
            gravity(&model, &mut data);
        })
    });
    g.bench_function("fk+ee_jacobian (J, dJ)", |b| {
        b.iter(|| {
            forward_kinematics(&model, &mut data, black_box(&x));
            ee_jacobian(&model, &mut data);
        })
    });
    g.bench_function("fk+center_of_mass (x_g, J_g, dJ_g)", |b| {
        b.iter(|| {
            forward_kinematics(&model, &mut data, black_box(&x));
            center_of_mass(&model, &mut data);
        })
    });
    g.bench_function("forward_dynamics", |b| b.iter(|| forward_dynamics(&model, &mut data, black_box(&x), black_box(&tau), &[]).unwrap()));
    g.bench_function("aba (forward dynamics)", |b| b.iter(|| aba(&model, &mut data, black_box(&x), black_box(&tau), &[]).unwrap()));
    g.bench_function("rk4_step (4 x aba)", |b| b.iter(|| rk4_step(black_box(&x), 1e-3, |s| aba(&model, &mut data, s, &tau, &[])).unwrap()));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
