//! The FMUs under fuzzing, by index (a case's first byte picks one).

use crate::sequence::{run_calls, Call};
use std::time::Duration;

pub const MODELS: [&str; 4] = ["AerialManipulatorPlant", "AerialManipulatorController", "Trajectory", "WrenchSource"];

/// [`run_calls`] for the model `index` modulo the number of models.
pub fn run(index: usize, calls: &[Call], keep: &dyn Fn(usize) -> bool, call_bound: Duration) -> Result<(), String> {
    match index % MODELS.len() {
        0 => run_calls::<fmu_plant::PlantFmu>(calls, keep, call_bound),
        1 => run_calls::<fmu_controller::ControllerFmu>(calls, keep, call_bound),
        2 => run_calls::<fmu_trajectory::TrajectoryFmu>(calls, keep, call_bound),
        _ => run_calls::<fmu_wrench::WrenchSource>(calls, keep, call_bound),
    }
}
