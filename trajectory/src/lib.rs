//! Reference trajectories for the aerial-manipulator law, pure math (no FMI): one
//! [`RefSample`] per instant with the derivative chain the law needs.
//! - [`paper`]: the paper's reference, eqs (27)–(33), analytic;
//! - [`taylor`]: a sample carried forward by its own derivatives (the controller's prediction);
//! - [`waypoints`]: a mission from a table of timed poses ([`WaypointTrajectory`]), built from
//!   - [`min_snap`]: minimum-snap degree-9 splines in R^D, C⁴ through their knots,
//!   - [`so3`]: orientations on SO(3) through rotations with continuous ω, ω̇;
//! - [`csv`]: the waypoint table as CSV.
//!
//! The formulas: `docs/spec/trajectory.md`.

pub mod csv;
pub mod min_snap;
pub mod paper;
pub mod sample;
pub mod so3;
pub mod taylor;
pub mod waypoints;

pub use csv::{parse_csv, to_csv};
pub use paper::ReferenceParams;
pub use sample::{b1d_of_heading, RefSample};
pub use waypoints::{Waypoint, WaypointError, WaypointTrajectory, MAX_WAYPOINTS};

pub type V3 = nalgebra::Vector3<f64>;
pub type M3 = nalgebra::Matrix3<f64>;
