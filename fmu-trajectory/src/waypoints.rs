//! The waypoint parameters of the Trajectory FMU: `waypoints.count` slots
//! `waypoint{k}.time`, `.position[3]`, `.quaternion[4]` (w, x, y, z), `.q3`, `.heading`, or
//! the CSV file `waypoints.file` (`trajectory::waypoints::parse_csv`), and the trajectory
//! through them.

use crate::vrs;
use fmi_export::model_description::{Table, Var, Vr};
use fmi_export::Values;
use std::path::Path;
use trajectory::waypoints::{Q3_LIMIT, QUATERNION_TOLERANCE};
use trajectory::{parse_csv, Waypoint, WaypointTrajectory, V3};

/// Number of waypoint parameter slots (more waypoints: `waypoints.file`).
pub const SLOTS: usize = 16;
/// Bounds of a slot's time (s), position coordinates (m) and heading (rad).
pub use fmu_common::TIME_BOUND;
pub const POSITION_BOUND: f64 = 1e6;
pub const HEADING_BOUND: f64 = 1e3;

/// Value references of one slot (`position`, `quaternion`: the first element).
#[derive(Clone, Copy, Debug)]
pub struct WaypointVrs {
    pub time: Vr,
    pub position: Vr,
    pub quaternion: Vr,
    pub q3: Vr,
    pub heading: Vr,
}

impl WaypointVrs {
    /// Declares slot `k` (1-based).
    pub fn add(t: &mut Table, k: usize) -> WaypointVrs {
        let name = |s: &str| format!("waypoint{k}.{s}");
        let par = |s: &str, u: &str, d: &str, bound: f64| {
            Var::real(&name(s)).parameter().unit(u).describe(&format!("Waypoint {k}: {d}")).min(-bound).max(bound)
        };
        WaypointVrs {
            time: t.add(
                par("time", "s", "time at which the end-effector is at this pose (increasing with k)", TIME_BOUND).start(k as f64 - 1.0),
            ),
            position: t.add_vector(par("position", "m", "end-effector position, world frame", POSITION_BOUND), &[0.0; 3]),
            quaternion: t.add_vector(
                par(
                    "quaternion",
                    "1",
                    "end-effector orientation, unit quaternion (w, x, y, z), end-effector -> world",
                    1.0 + QUATERNION_TOLERANCE,
                ),
                &[1.0, 0.0, 0.0, 0.0],
            ),
            q3: t.add(par("q3", "rad", "joint 3 reference q3d (within the joint's limit)", Q3_LIMIT).start(0.0)),
            heading: t.add(
                par("heading", "rad", "heading phi4 (not wrapped: consecutive values are joined as they are)", HEADING_BOUND).start(0.0),
            ),
        }
    }

    fn read(&self, v: &Values) -> Waypoint {
        let p = v.array::<3>(self.position);
        Waypoint {
            time: v.real[self.time],
            position: V3::new(p[0], p[1], p[2]),
            quaternion: v.array::<4>(self.quaternion),
            q3: v.real[self.q3],
            heading: v.real[self.heading],
        }
    }
}

/// The waypoints of the parameters (or the file) and the trajectory through them.
pub fn build(v: &Values, resources: Option<&Path>, com_offset: V3) -> Result<WaypointTrajectory, String> {
    let r = vrs();
    let file = &v.string[r.file];
    if file.is_empty() {
        let n = v.integer[r.count];
        if !(1..=SLOTS as i32).contains(&n) {
            return Err(format!("mode = 2 (waypoints) needs waypoints.count in 1..{} or waypoints.file; waypoints.count = {n}", SLOTS));
        }
        let points: Vec<Waypoint> = r.slots[..n as usize].iter().map(|s| s.read(v)).collect();
        WaypointTrajectory::new(&points, com_offset).map_err(|e| format!("{e} (the parameters waypoint{}.*)", e.row))
    } else {
        let path = Path::new(file);
        let path = match resources {
            Some(dir) if path.is_relative() => dir.join(path),
            _ => path.to_path_buf(),
        };
        let text = std::fs::read_to_string(&path).map_err(|e| format!("waypoints.file = '{file}': cannot read {}: {e}", path.display()))?;
        let points = parse_csv(&text).map_err(|e| format!("waypoints.file = '{file}': {e}"))?;
        WaypointTrajectory::new(&points, com_offset).map_err(|e| format!("waypoints.file = '{file}': {e}"))
    }
}
