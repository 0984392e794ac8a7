//! Reference trajectories for the aerial-manipulator law, pure math (no FMI): one
//! [`RefSample`] per instant with the derivative chain the law needs.
//! - [`paper`]: the paper's reference, eqs (27)–(33), analytic;
//! (waypoint missions and the Taylor continuation follow in their own modules).

pub mod paper;
pub mod sample;

pub use paper::ReferenceParams;
pub use sample::{b1d_of_heading, RefSample};

pub type V3 = nalgebra::Vector3<f64>;
pub type M3 = nalgebra::Matrix3<f64>;
