//! Reference trajectories for the aerial-manipulator law, pure math (no FMI): one
//! [`RefSample`] per instant with the derivative chain the law needs.
//! - [`paper`]: the paper's reference, eqs (27)–(33), analytic;
//! - [`taylor`]: a sample carried forward by its own derivatives (the controller's prediction);
//! (waypoint missions follow in their own modules).

pub mod min_snap;
pub mod paper;
pub mod sample;
pub mod so3;
pub mod taylor;

pub use paper::ReferenceParams;
pub use sample::{b1d_of_heading, RefSample};

pub type V3 = nalgebra::Vector3<f64>;
pub type M3 = nalgebra::Matrix3<f64>;
