//! The plant's actuator lag `T ẏ = u − y` on thrust and body torques: its state is the
//! closed-form solution under the held input whatever the substeps; the base feels the
//! continuous lag (against a plant without lag driven by the lag's exact values at a
//! hundredth of the step); through FMI the `lag.*` parameters drive `applied.*`, FMU states
//! carry the lag, and a channel with a lag of 0 passes its input through.

use dynamics::*;
use fmi_export::{Context, Instance, Logger};
use fmu_plant::plant::*;
use fmu_plant::{vrs, PlantFmu};
use nalgebra::SVector;

const LAG: [f64; 4] = [0.04551, 0.02, 0.03, 0.05];

fn hover() -> AerialManipulatorState {
    State {
        p: scenario::HOVER_BASE_POSITION.into(),
        r: dynamics::spatial::Mat3::identity(),
        q: SVector::from(scenario::hover_q()),
        v: SVector::zeros(),
    }
}

fn plant(lag: [f64; 4], max_step: f64) -> Plant {
    let model = AerialManipulator::bundled(DEFAULT_ARMATURE).unwrap();
    Plant::new(model, PlantParams { lag, max_step, ..PlantParams::default() }, hover())
}

/// A command that moves: hover thrust plus steps and ramps on thrust and torques.
fn command(k: usize, weight: f64) -> Inputs {
    let t = k as f64 * 1e-3;
    let mut u = Inputs { thrust: weight + if t >= 0.02 { 40.0 } else { 0.0 }, ..Inputs::default() };
    u.torque = dynamics::spatial::Vec3::new(3.0 * (20.0 * t).sin(), if t >= 0.05 { -2.0 } else { 1.0 }, 0.5);
    u
}

#[test]
fn the_lag_state_is_exact_under_a_held_input_whatever_the_substeps() {
    for max_step in [1e-3, 1e-4] {
        let mut p = plant(LAG, max_step);
        let w = p.model.total_mass * p.model.gravity;
        let u0 = command(0, w);
        p.step(&u0, 1e-3).unwrap();
        // the first step starts the lag at its (clamped) inputs: nothing moves yet
        let y0 = [u0.thrust, u0.torque[0], u0.torque[1], u0.torque[2]];
        assert_eq!(p.lag.unwrap(), y0);
        let mut y = y0;
        for k in 1..100 {
            let u = command(k, w);
            p.step(&u, 1e-3).unwrap();
            let target = [u.thrust, u.torque[0], u.torque[1], u.torque[2]];
            for c in 0..4 {
                y[c] = target[c] + (y[c] - target[c]) * (-1e-3 / LAG[c]).exp();
                let got = p.lag.unwrap()[c];
                assert!((got - y[c]).abs() <= 1e-14 * y[c].abs().max(1.0), "max_step {max_step}, step {k}, channel {c}: {got} vs {}", y[c]);
            }
            // what the FMU reports as applied is the lag's state
            let (a, _) = p.applied(&u);
            assert_eq!([a.thrust, a.torque[0], a.torque[1], a.torque[2]], p.lag.unwrap());
        }
    }
    // a command beyond the limits: the lag runs towards the clamped value and stays inside
    let mut p = plant(LAG, 1e-3);
    let l = p.params.limits;
    p.step(&Inputs { thrust: l.thrust_max, ..Inputs::default() }, 1e-3).unwrap();
    for _ in 0..1000 {
        p.step(&Inputs { thrust: 10.0 * l.thrust_max, ..Inputs::default() }, 1e-3).unwrap();
        assert!(p.lag.unwrap()[0] <= l.thrust_max);
    }
}

#[test]
fn the_base_feels_the_continuous_lag() {
    // the plant with the lag, 200 communication steps of 1 ms (one RK4 substep each)
    let mut lagged = plant(LAG, 1e-3);
    let w = lagged.model.total_mass * lagged.model.gravity;
    // reference: the plant without lag, 100 steps of 10 µs per millisecond, each with the
    // lag's exact value at its midpoint (the midpoint rule: O(10 µs²) in the input integral)
    let fine = 100;
    let mut reference = plant([0.0; 4], 1e-3);
    // the mutant the test must tell apart: the lag's value held from each step's start
    let mut held = plant([0.0; 4], 1e-3);
    // and the harness's former scheme: the lag's mean over each step, held
    let mut mean = plant([0.0; 4], 1e-3);
    let mut y = [0.0; 4];
    let (mut err, mut err_held, mut err_mean): (f64, f64, f64) = (0.0, 0.0, 0.0);
    for k in 0..200 {
        let u = command(k, w);
        let target = [u.thrust, u.torque[0], u.torque[1], u.torque[2]];
        if k == 0 {
            y = target;
        }
        lagged.step(&u, 1e-3).unwrap();
        let at = |tau: f64| {
            let mut a = u;
            a.thrust = lag_value(y[0], target[0], LAG[0], tau);
            for c in 0..3 {
                a.torque[c] = lag_value(y[1 + c], target[1 + c], LAG[1 + c], tau);
            }
            a
        };
        for i in 0..fine {
            let h = 1e-3 / fine as f64;
            reference.step(&at((i as f64 + 0.5) * h), h).unwrap();
        }
        held.step(&at(0.0), 1e-3).unwrap();
        let mut m = u;
        let avg = |c: usize| {
            let e = (-1e-3 / LAG[c]).exp();
            target[c] + (y[c] - target[c]) * LAG[c] / 1e-3 * (1.0 - e)
        };
        m.thrust = avg(0);
        for c in 0..3 {
            m.torque[c] = avg(1 + c);
        }
        mean.step(&m, 1e-3).unwrap();
        y = std::array::from_fn(|c| lag_value(y[c], target[c], LAG[c], 1e-3));
        let pose = |p: &Plant| (p.x.p, p.x.r, p.x.q);
        let d = |a: &Plant, b: &Plant| {
            let (pa, ra, qa) = pose(a);
            let (pb, rb, qb) = pose(b);
            (pa - pb).norm() + (ra - rb).norm() + (qa - qb).norm()
        };
        err = err.max(d(&lagged, &reference));
        err_held = err_held.max(d(&held, &reference));
        err_mean = err_mean.max(d(&mean, &reference));
    }
    eprintln!(
        "0.2 s under a moving command, max pose distance to the fine reference: in-plant lag {err:.2e}, \
         the lag's mean over each step {err_mean:.2e}, its value at each step's start {err_held:.2e}"
    );
    assert!(err <= 1e-9, "{err:e}");
    assert!(err_held >= 1e3 * err.max(1e-12), "the comparison cannot tell a held lag apart: {err_held:e}");
    assert!(err_mean >= 10.0 * err.max(1e-12), "the comparison cannot tell the step mean apart: {err_mean:e}");
}

fn instance(name: &str) -> Instance<PlantFmu> {
    let ctx = Context { instance_name: name.into(), resources: None };
    let mut i = Instance::<PlantFmu>::new(Logger::silent(name), ctx).unwrap();
    i.setup_experiment(None, 0.0, None).unwrap();
    i.enter_initialization_mode().unwrap();
    i
}

fn set_lag(i: &mut Instance<PlantFmu>, lag: [f64; 4]) {
    let r = vrs();
    i.set_real(&[r.lag_thrust, r.lag_torque, r.lag_torque + 1, r.lag_torque + 2], &lag).unwrap();
}

fn applied(i: &mut Instance<PlantFmu>) -> [f64; 4] {
    let r = vrs();
    let mut out = [0.0; 4];
    i.get_real(&[r.applied_thrust, r.applied_torque, r.applied_torque + 1, r.applied_torque + 2], &mut out).unwrap();
    out
}

fn set_command(i: &mut Instance<PlantFmu>, u: &Inputs) {
    let c = vrs().commands.clone();
    i.set_real(&[c.thrust, c.torque, c.torque + 1, c.torque + 2], &[u.thrust, u.torque[0], u.torque[1], u.torque[2]]).unwrap();
}

fn base_position(i: &mut Instance<PlantFmu>) -> [f64; 3] {
    let p = vrs().state.base_position;
    let mut out = [0.0; 3];
    i.get_real(&[p, p + 1, p + 2], &mut out).unwrap();
    out
}

#[test]
fn through_fmi_the_lag_parameters_drive_applied_and_fmu_states_carry_the_lag() {
    let w = plant(LAG, 1e-3).model.total_mass * 9.81;
    let mut i = instance("lag");
    set_lag(&mut i, LAG);
    i.exit_initialization_mode().unwrap();
    let mut t = 0.0;
    let run = |i: &mut Instance<PlantFmu>, k0: usize, n: usize, t: &mut f64| {
        let mut out = Vec::new();
        for k in k0..k0 + n {
            set_command(i, &command(k, w));
            i.do_step(*t, 1e-3).unwrap();
            *t += 1e-3;
            out.push((applied(i), base_position(i)));
        }
        out
    };
    run(&mut i, 0, 30, &mut t);
    // mid-lag (thrust step at 20 ms): the applied thrust is between the old and new command
    let a = applied(&mut i);
    assert!(a[0] > w && a[0] < w + 40.0, "applied.thrust {} not between {w} and {}", a[0], w + 40.0);
    let saved = i.save_state("get").unwrap();
    let t_saved = t;
    let first = run(&mut i, 30, 50, &mut t);
    i.load_state("fmi2SetFMUstate", &saved).unwrap();
    t = t_saved;
    let again = run(&mut i, 30, 50, &mut t);
    assert_eq!(first, again, "the continuation after a restore differs");
    // a state whose lag is not finite is refused, naming it
    let mut j = instance("lag-nan");
    set_lag(&mut j, LAG);
    j.exit_initialization_mode().unwrap();
    set_command(&mut j, &command(0, w));
    j.do_step(0.0, 1e-3).unwrap();
    let good = j.save_state("get").unwrap();
    let y0 = command(0, w).thrust.to_le_bytes();
    // the model's part comes last: the last occurrence of the value is the lag state
    let at = good.windows(8).rposition(|b| b == y0).expect("the lag state in the FMU state");
    let mut bad = good.clone();
    bad[at..at + 8].copy_from_slice(&f64::NAN.to_le_bytes());
    let n = bad.len();
    // the checksum (last 8 bytes) covers the payload: recompute it
    let guid_len = u64::from_le_bytes(bad[12..20].try_into().unwrap()) as usize;
    let p0 = 20 + guid_len + 8;
    let sum = fmi_export::model_description::fnv1a(&bad[p0..n - 8], 0);
    bad[n - 8..].copy_from_slice(&sum.to_le_bytes());
    let e = j.load_state("fmi2SetFMUstate", &bad).unwrap_err();
    assert!(e.contains("applied.thrust = NaN is not finite"), "{e}");
}

#[test]
fn a_lag_of_zero_is_the_plant_without_it_channel_by_channel() {
    let w = plant(LAG, 1e-3).model.total_mass * 9.81;
    // no lag: applied.* is the clamped input at once (direct feedthrough), and the FMU is the
    // plain plant; a lag on the thrust only: the torques still pass through at once
    for lag in [[0.0; 4], [LAG[0], 0.0, 0.0, 0.0]] {
        let mut p = plant(lag, 1e-3);
        let mut i = instance("no-lag");
        set_lag(&mut i, lag);
        i.exit_initialization_mode().unwrap();
        for k in 0..100 {
            let u = command(k, w);
            set_command(&mut i, &u);
            let a = applied(&mut i);
            assert_eq!(a[1..], [u.torque[0], u.torque[1], u.torque[2]], "lag {lag:?}");
            if lag[0] == 0.0 {
                assert_eq!(a[0], u.thrust);
            } else if k > 20 {
                assert!(a[0] < u.thrust, "the lagged thrust follows its step at 20 ms");
            }
            i.do_step(k as f64 * 1e-3, 1e-3).unwrap();
            p.step(&u, 1e-3).unwrap();
        }
        assert_eq!(base_position(&mut i), [p.x.p[0], p.x.p[1], p.x.p[2]]);
    }
}
