//! The plant reuses the kinematics its outputs computed at the end of a step for the first
//! RK4 stage of the next one: the trajectory is the one without any reuse, to the last bit,
//! whatever happens to the state in between (a restored state, a state set and set back), with
//! external wrenches, joint torques and several substeps.

use dynamics::*;
use fmu_plant::plant::*;
use nalgebra::SVector;

fn start() -> AerialManipulatorState {
    State {
        p: scenario::HOVER_BASE_POSITION.into(),
        r: dynamics::lie::so3_exp_and_v(&dynamics::spatial::Vec3::new(0.05, -0.03, 0.2)).0,
        q: SVector::from(scenario::hover_q()),
        v: SVector::from_fn(|i, _| 0.2 * ((i + 1) as f64).sin()),
    }
}

fn plant(max_step: f64) -> Plant {
    let model = AerialManipulator::bundled(DEFAULT_ARMATURE).unwrap();
    Plant::new(model, PlantParams { max_step, ..PlantParams::default() }, start())
}

fn command(k: usize, weight: f64) -> Inputs {
    let t = k as f64 * 1e-3;
    let mut u = Inputs { thrust: weight + 30.0 * (7.0 * t).sin(), ..Inputs::default() };
    u.torque = dynamics::spatial::Vec3::new(2.0 * (20.0 * t).sin(), -1.0, 0.5);
    u.tau = SVector::from_fn(|i, _| 5.0 * ((i as f64) + 10.0 * t).cos());
    u.ee_force = dynamics::spatial::Vec3::new(3.0, -2.0, 1.0);
    u.base_moment = dynamics::spatial::Vec3::new(0.0, 0.4, -0.2);
    u
}

#[test]
fn reused_kinematics_give_the_trajectory_without_reuse_bit_for_bit() {
    for max_step in [1e-3, 4e-4] {
        let (mut reusing, mut fresh) = (plant(max_step), plant(max_step));
        let weight = reusing.model.total_mass * reusing.model.gravity;
        let other = start();
        for k in 0..300 {
            let u = command(k, weight);
            if k % 50 == 23 {
                // a state set from outside after the outputs: the stale kinematics must not be used
                reusing.x.v[7] += 1e-3;
                fresh.x.v[7] += 1e-3;
            }
            // the FMU's pattern: outputs after every step (their kinematics are then reused)
            reusing.step(&u, 1e-3).unwrap();
            let o = reusing.outputs();
            if k % 50 == 7 {
                // a state set from outside (FMU state restore, initialization) and set back
                let x = reusing.x;
                reusing.x = other;
                let _ = reusing.outputs();
                reusing.x = x;
            }
            // never an output: every stage computes its kinematics
            fresh.step(&u, 1e-3).unwrap();
            assert!(reusing.x.same_bits(&fresh.x), "step {k}, max_step {max_step}: the trajectories differ");
            assert!(o.energy.is_finite());
        }
    }
}
