//! The law in closed loop with the rigid-body plant (no FMI), from scenario.md's hover state.

mod common;

use common::*;
use fmu_controller::law::ControllerParams;
use fmu_plant::plant::{Inputs, Plant, PlantParams};

#[test]
fn sampled_nominal_run_tracks_the_end_effector() {
    let mut ctl = controller(ControllerParams::default());
    let mut plant = Plant::new(ctl.model.clone(), PlantParams::default(), hover());
    let dt = 1e-3;
    let mut worst: f64 = 0.0;
    let mut sat_late = 0;
    let mut thrust = (f64::INFINITY, f64::NEG_INFINITY);
    for k in 0..20_000 {
        let t = k as f64 * dt;
        let out = ctl.evaluate(t, &plant.x).expect("control evaluates");
        if t >= 2.0 {
            worst = worst.max((out.ee_position - out.reference.x_ed[0]).norm());
            thrust = (thrust.0.min(out.thrust), thrust.1.max(out.thrust));
        }
        if t > 0.1 && out.saturated {
            sat_late += 1;
        }
        if k % 1000 == 0 {
            eprintln!(
                "t={t:5.1} ee err {:.3e} com err {:.3e} eR {:.2e} cond {:.1}",
                (out.ee_position - out.reference.x_ed[0]).norm(),
                out.com.x_err.norm(),
                out.attitude.e_r.norm(),
                out.task.cond_j3
            );
        }
        let u = Inputs { thrust: out.thrust, torque: out.torque, tau: out.tau, ..Default::default() };
        plant.step(&u, dt).unwrap();
    }
    eprintln!("EE error max on [2, 20] s: {worst:.3e} m; thrust {thrust:?}; saturated samples after 0.1 s: {sat_late}");
    assert!(worst <= 0.5e-3, "EE position error {worst:e} m");
    assert_eq!(sat_late, 0);
}
