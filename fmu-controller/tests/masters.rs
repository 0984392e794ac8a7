//! The closed loop is the same whichever way a master orders its calls: FMI 2.0-conforming
//! Gauss-Seidel with `sampling.predict = false`, and Jacobi (exchange after every FMU
//! stepped) with the default prediction, reproduce the feedthrough loop.

mod cosim;
use cosim::{Loop, Master};

const H: f64 = 1e-3;
const STEPS: usize = 1500;

fn max_diff(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    a.iter().zip(b).flat_map(|(x, y)| (0..3).map(move |k| (x[k] - y[k]).abs())).fold(0.0, f64::max)
}

fn run(master: Master, predict: bool) -> Vec<[f64; 3]> {
    Loop::new(master, predict, H).run(STEPS)
}

#[test]
fn gauss_seidel_without_prediction_is_the_feedthrough_loop() {
    let ft = run(Master::Feedthrough, true);
    let gs = run(Master::GaussSeidel, false);
    let d = max_diff(&ft, &gs);
    assert!(d <= 1e-13, "conforming Gauss-Seidel differs from feedthrough by {d:e} m");
}

#[test]
fn jacobi_with_prediction_is_the_feedthrough_loop() {
    let ft = run(Master::Feedthrough, true);
    let jac = run(Master::Jacobi, true);
    let d = max_diff(&ft, &jac);
    assert!(d <= 1e-11, "Jacobi with prediction differs from feedthrough by {d:e} m");
    // without the prediction, the one-step transport delay shows
    let delayed = run(Master::Jacobi, false);
    let dd = max_diff(&ft, &delayed);
    assert!(dd > 1e-5, "Jacobi without prediction differs from feedthrough by only {dd:e} m");
}

#[test]
fn gauss_seidel_with_prediction_leads_by_a_step() {
    // predicting in a master that applies the outputs over the step just taken acts one
    // step early (with the order detection off): sampling.predict = false is the setting
    let c = fmu_controller::vrs();
    let ft = run(Master::Feedthrough, true);
    let gs = Loop::configured(Master::GaussSeidel, H, &[(c.detect_order, false), (c.correct_prediction, false)], &[]).run(STEPS);
    assert!(max_diff(&ft, &gs) > 1e-5);
}

#[test]
fn the_prediction_learns_what_the_model_lacks() {
    // a constant external force on the end-effector that only the plant knows: the
    // prediction's residual brings the Jacobi loop back to the feedthrough loop
    let (p, c) = (fmu_plant::vrs(), fmu_controller::vrs());
    let push = [(p.ee_force, 15.0), (p.ee_force + 1, -10.0), (p.base_force + 2, 30.0)];
    let run = |master, correct| {
        // (the master declared Jacobi: the residual is used from the first step)
        Loop::configured(master, H, &[(c.predict, true), (c.correct_prediction, correct), (c.detect_order, false)], &push).run(STEPS)
    };
    let ft = run(Master::Feedthrough, true);
    let (with, without) = (max_diff(&ft, &run(Master::Jacobi, true)), max_diff(&ft, &run(Master::Jacobi, false)));
    assert!(with < 0.05 * without, "Jacobi vs feedthrough: {with:e} m with the residual, {without:e} m without");
}

#[test]
fn fmu_states_restore_the_prediction() {
    use fmi_export::Instance;
    use fmu_controller::ControllerFmu;
    use fmu_plant::PlantFmu;
    let mut l = Loop::new(Master::Jacobi, true, H);
    for k in 0..300 {
        l.step(k);
    }
    let (sp, sc) =
        (cosim::inst::<PlantFmu>(l.plant).save_state("get").unwrap(), cosim::inst::<ControllerFmu>(l.ctl).save_state("get").unwrap());
    let (cmd0, state0) = (l.cmd.clone(), l.state.clone());
    let first: Vec<_> = (300..500)
        .map(|k| {
            l.step(k);
            l.ee.clone()
        })
        .collect();
    let _ = Instance::<PlantFmu>::check_state(&sp).unwrap();
    cosim::inst::<PlantFmu>(l.plant).load_state("set", &sp).unwrap();
    cosim::inst::<ControllerFmu>(l.ctl).load_state("set", &sc).unwrap();
    // the master's own buffers are part of its state, too
    (l.cmd, l.state) = (cmd0, state0);
    let again: Vec<_> = (300..500)
        .map(|k| {
            l.step(k);
            l.ee.clone()
        })
        .collect();
    assert_eq!(first, again);
}

#[test]
fn the_controller_tells_gauss_seidel_from_jacobi() {
    // with default parameters: the first 20 predictions tell which interval the master
    // applies the outputs to; a Gauss-Seidel master then gets the law at the inputs' time
    let (p, c) = (fmu_plant::vrs(), fmu_controller::vrs());
    let push = [(p.ee_force, 15.0), (p.ee_force + 1, -10.0), (p.base_force + 2, 30.0)];
    // 3 s: the 20 ms lead excites the attitude loop's slow mode (Table II: a pole at
    // -1.26 rad/s, (23c) per axis s² + (k_ω/Λ̄)s + k_R/Λ̄), which needs seconds to fade
    let steps = 3 * STEPS;
    for wrench in [&[][..], &push[..]] {
        let ft = Loop::configured(Master::Feedthrough, H, &[], wrench).run(steps);
        for (master, expected) in [(Master::GaussSeidel, 1.0), (Master::Jacobi, 0.0)] {
            let mut l = Loop::configured(master, H, &[], wrench);
            let ee = l.run(steps);
            let beta = l.controller_real(c.order_coefficient);
            assert!((beta - expected).abs() < 0.1, "{master:?}: regression coefficient {beta}");
            let predicting = {
                let mut b = [false];
                cosim::inst::<fmu_controller::ControllerFmu>(l.ctl).get_boolean(&[c.flag_predicting], &mut b).unwrap();
                b[0]
            };
            assert_eq!(predicting, master == Master::Jacobi);
            // the last half second: the loops have met again (GS: after a 20 ms lead)
            let tail = steps - 500;
            let d = max_diff(&ft[tail..], &ee[tail..]);
            eprintln!("{master:?}, wrench {}: {d:e} m from feedthrough over the last 0.5 s", !wrench.is_empty());
            assert!(d < 5e-5, "{master:?}, wrench {}: {d:e} m from feedthrough", !wrench.is_empty());
        }
    }
}

#[test]
fn a_master_that_sets_and_reads_again_after_the_exchange_is_the_jacobi_loop() {
    // ecos, after every exchange, sets each FMU's inputs and reads its outputs once more (not
    // transferred): the controller evaluates the law again for the state just set, but what
    // the plant holds and the prediction assumes stay those of the first read. Bit for bit
    // the Jacobi loop: with an unknown wrench (the residual at work) and with the actuator lag
    // in the plant against the robustified law (actuator model and observer).
    let (p, c) = (fmu_plant::vrs(), fmu_controller::vrs());
    let push = [(p.ee_force, 15.0), (p.ee_force + 1, -10.0), (p.base_force + 2, 30.0)];
    let tc = 0.04551;
    let lagged = [(p.lag_thrust, tc), (p.lag_torque, tc), (p.lag_torque + 1, tc), (p.lag_torque + 2, tc)];
    let robust = [
        (c.robust_lag, tc),
        (c.robust_observer, 10.0),
        (c.robust_sample_time, H),
        (c.lambda_bar, 1.0),
        (c.lambda_bar + 1, 1.0),
        (c.lambda_bar + 2, 1.0),
        (c.k_r, 400.0),
        (c.k_w, 40.0),
    ];
    let gyro = [(p.gyroscope, true)];
    type Case<'a> = (&'a str, &'a [(u32, f64)], &'a [(u32, bool)], &'a [(u32, f64)]);
    let cases: [Case; 2] = [("unknown wrench", &[], &[], &push), ("lag, gyroscope, robustified law", &robust, &gyro, &lagged)];
    for (name, ctl_reals, plant_bools, plant_reals) in cases {
        let run = |m| Loop::configured_all(m, H, &[], ctl_reals, plant_bools, plant_reals).run(STEPS);
        let (jac, ecos) = (run(Master::Jacobi), run(Master::JacobiRereading));
        let d = max_diff(&jac, &ecos);
        assert_eq!(d, 0.0, "{name}: the re-reading master is {d:e} m from Jacobi");
        // and the case is not trivial: the loop moves
        assert!(max_diff(&jac[..1], &jac[STEPS - 1..]) > 1e-4, "{name}");
    }
}
