//! The plant's physics without FMI: conservation laws in free flight, ballistic CoM under
//! gravity, the rotor gyroscope against a hand computation, and input clamping.

use dynamics::spatial::{Mat3, Vec3};
use dynamics::*;
use fmu_plant::plant::*;
use nalgebra::SVector;

fn model(g: f64) -> AerialManipulator {
    let mut m = AerialManipulator::bundled(DEFAULT_ARMATURE).unwrap();
    m.gravity = g;
    m
}

fn moving_state() -> AerialManipulatorState {
    let (r, _) = dynamics::lie::so3_exp_and_v(&Vec3::new(0.2, -0.4, 0.9));
    let q = SVector::from(scenario::hover_q());
    let v = SVector::<f64, 13>::from_column_slice(&[0.4, -0.3, 0.2, 0.3, -0.5, 0.8, 0.6, -0.4, 0.5, 0.7, -0.6, 0.9, 1.2]);
    State { p: Vec3::new(0.3, -0.5, 2.0), r, q, v }
}

#[test]
fn free_flight_conserves_energy_and_momenta() {
    let mut plant = Plant::new(model(0.0), PlantParams::default(), moving_state());
    let o0 = plant.outputs();
    let (p0, l0) = plant.momenta();
    let (mut de, mut dp, mut dl): (f64, f64, f64) = (0.0, 0.0, 0.0);
    for _ in 0..10_000 {
        plant.step(&Inputs::default(), 1e-3).unwrap();
        let o = plant.outputs();
        let (p, l) = plant.momenta();
        de = de.max((o.energy - o0.energy).abs() / o0.energy.abs());
        dp = dp.max((p - p0).norm() / p0.norm());
        dl = dl.max((l - l0).norm() / l0.norm());
    }
    let r = plant.x.r;
    eprintln!("10 s free flight at 1 ms: energy drift {de:.2e}, linear momentum {dp:.2e}, angular momentum {dl:.2e}");
    assert!(de <= 1e-9 && dp <= 1e-9 && dl <= 1e-9, "{de:e} {dp:e} {dl:e}");
    assert!((r.transpose() * r - Mat3::identity()).norm() <= 1e-12);
}

#[test]
fn under_gravity_the_com_is_ballistic() {
    let mut plant = Plant::new(model(9.81), PlantParams::default(), moving_state());
    let o0 = plant.outputs();
    let mut worst: f64 = 0.0;
    for k in 1..=1000 {
        plant.step(&Inputs::default(), 1e-3).unwrap();
        let t = k as f64 * 1e-3;
        let expect = o0.com + o0.com_velocity * t - Vec3::new(0.0, 0.0, 0.5 * 9.81 * t * t);
        worst = worst.max((plant.outputs().com - expect).norm());
    }
    eprintln!("CoM vs x0 + v0 t - g t^2/2 over 1 s: {worst:.2e} m");
    assert!(worst <= 1e-9, "{worst:e}");
}

#[test]
fn rotor_gyroscope_torque_matches_a_hand_computation() {
    let rotors: Vec<Rotor> = (0..2)
        .map(|k| Rotor {
            inertia: scenario::ROTOR_INERTIA,
            speed: if k == 0 { 1.0 } else { -1.0 } * scenario::ROTOR_SPEED,
            axis: Vec3::from(scenario::rotor_axis(k)),
        })
        .collect();
    let plant = Plant::new(model(9.81), PlantParams { rotors: rotors.clone(), ..Default::default() }, moving_state());
    // by hand: J = 1.3·2.54²/12, Ω = ±26π, axes (0, ∓sin 12°, cos 12°) → H = (0, −2 J Ω sin 12°, 0)
    let j = 1.3 * 2.54 * 2.54 / 12.0;
    let hy = -2.0 * j * 26.0 * std::f64::consts::PI * 12f64.to_radians().sin();
    assert!((hy - (-23.739)).abs() < 1e-3, "net rotor momentum {hy}");
    let w = Vec3::new(0.1, 0.2, 0.5);
    // −ω × (0, H_y, 0) = (ω_z H_y, 0, −ω_x H_y)
    let expect = Vec3::new(w.z * hy, 0.0, -w.x * hy);
    assert!((plant.gyroscopic_torque(&w) - expect).norm() < 1e-12);
    // and it acts on the dynamics exactly as an added body torque would
    let mut x = moving_state();
    x.v.fixed_rows_mut::<3>(3).copy_from(&w);
    let mut with = Plant::new(model(9.81), PlantParams { rotors, ..Default::default() }, x);
    let mut without = Plant::new(model(9.81), PlantParams::default(), x);
    let h = 1e-6;
    with.step(&Inputs::default(), h).unwrap();
    // the same torque applied as a held input: the same acceleration to O(h)
    let g = with.gyroscopic_torque(&w);
    without.step(&Inputs { torque: g, ..Default::default() }, h).unwrap();
    let (dv_with, dv_without) = ((with.x.v - x.v) / h, (without.x.v - x.v) / h);
    let mut free = Plant::new(model(9.81), PlantParams::default(), x);
    free.step(&Inputs::default(), h).unwrap();
    let dv_free = (free.x.v - x.v) / h;
    assert!((dv_with - dv_free).norm() > 1.0, "the gyroscope must change the acceleration");
    assert!((dv_with - dv_without).norm() < 1e-4 * (dv_with - dv_free).norm(), "{:e}", (dv_with - dv_without).norm());
}

#[test]
fn inputs_are_clamped_to_table_one() {
    let plant = Plant::new(model(9.81), PlantParams::default(), moving_state());
    let u = Inputs {
        thrust: 2000.0,
        torque: Vec3::new(-300.0, 10.0, 0.0),
        tau: SVector::from_column_slice(&[0.0, 200.0, 0.0, 0.0, 0.0, -31.0, 0.0]),
        ..Default::default()
    };
    let (a, c) = plant.clamp(&u);
    assert_eq!((a.thrust, a.torque.x, a.torque.y, a.tau[1], a.tau[5]), (980.6, -200.0, 10.0, 165.0, -30.0));
    assert!(c.thrust && c.torque && c.tau);
    let (_, c) = plant.clamp(&Inputs { thrust: -1.0, ..Default::default() });
    assert!(c.thrust && !c.torque && !c.tau);
}

/// A state whose accelerations overflow within a substep is reported as that, not as a
/// singular mass matrix (which ABA would also say of a non-finite state).
#[test]
fn an_overflowing_step_names_the_overflow_not_the_mass_matrix() {
    let mut x = moving_state();
    x.v[8] = 1e160; // joint 3's rate: the Coriolis terms go as its square
    let mut plant = Plant::new(model(9.81), PlantParams::default(), x);
    let e = plant.step(&Inputs::default(), 1e-3).unwrap_err();
    assert!(e.contains("the state became non-finite within the substep from t + 0 s: the accelerations overflowed"), "{e}");
    assert!(!e.contains("mass matrix"), "{e}");
}
