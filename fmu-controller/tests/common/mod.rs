#![allow(dead_code)] // shared by several test crates, each using part of it
use dynamics::spatial::{Mat3, Vec3};
use dynamics::*;
use fmu_controller::law::{Controller, ControllerParams};
use nalgebra::SVector;

pub fn hover() -> AerialManipulatorState {
    State { p: Vec3::from(scenario::HOVER_BASE_POSITION), r: Mat3::identity(), q: SVector::from(scenario::hover_q()), v: SVector::zeros() }
}

pub fn controller(params: ControllerParams) -> Controller {
    Controller::new(AerialManipulator::bundled(DEFAULT_ARMATURE).unwrap(), params).unwrap()
}
