//! The waypoint table as CSV.
//!
//! ```text
//! # a comment line; blank lines are skipped too
//! time, x,   y,   z,   qw,  qx,  qy,  qz,  q3,  heading
//! 0.0,  0.6, 0.0, 1.3, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0
//! 4.0,  1.1, 0.5, 1.5, 1.0, 0.0, 0.0, 0.0, 0.5, 1.25
//! ```
//!
//! The first line that is neither blank nor a comment (`#` as its first non-blank character) is
//! the header, exactly `time,x,y,z,qw,qx,qy,qz,q3,heading` (whitespace around the names
//! allowed); each further line is one waypoint with ten numbers in those columns: time s,
//! end-effector position m (world), orientation quaternion `w, x, y, z` (unit), joint 3
//! reference rad, heading φ4 rad (not wrapped). Errors name the 1-based line
//! ([`WaypointError::row`]) and, for a number, its column.

use crate::waypoints::{Waypoint, WaypointError, FIELDS, MAX_WAYPOINTS};
use std::fmt::Write;

/// The header line.
pub const CSV_HEADER: &str = "time,x,y,z,qw,qx,qy,qz,q3,heading";

fn at_line(line: usize, what: String) -> WaypointError {
    WaypointError { row: line, message: format!("line {line}: {what}") }
}

/// The waypoints of a CSV table (the format of the module doc). The values are checked to be
/// finite numbers here; the rest of the checks are [`crate::WaypointTrajectory::new`]'s.
pub fn parse_csv(text: &str) -> Result<Vec<Waypoint>, WaypointError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut header_seen = false;
    let mut out = Vec::new();
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        let s = raw.trim();
        if s.is_empty() || s.starts_with('#') {
            continue;
        }
        let cells: Vec<&str> = s.split(',').map(str::trim).collect();
        if !header_seen {
            if cells != FIELDS {
                return Err(at_line(line, format!("the header is '{s}' but must be exactly '{CSV_HEADER}'")));
            }
            header_seen = true;
            continue;
        }
        if cells.len() != FIELDS.len() {
            return Err(at_line(line, format!("{} fields, expected {} ({CSV_HEADER})", cells.len(), FIELDS.len())));
        }
        if out.len() == MAX_WAYPOINTS {
            return Err(at_line(line, format!("more than {MAX_WAYPOINTS} waypoints")));
        }
        let mut v = [0.0; 10];
        for (j, cell) in cells.iter().enumerate() {
            let x: f64 = cell.parse().map_err(|_| at_line(line, format!("column {}: '{cell}' is not a number", FIELDS[j])))?;
            if !x.is_finite() {
                return Err(at_line(line, format!("column {}: '{cell}' is not a finite number", FIELDS[j])));
            }
            v[j] = x;
        }
        out.push(Waypoint::from_fields(&v));
    }
    if !header_seen {
        return Err(at_line(text.lines().count().max(1), format!("no header line (expected '{CSV_HEADER}')")));
    }
    Ok(out)
}

/// The waypoints as a CSV table that [`parse_csv`] reads back exactly (shortest round-trip
/// decimal form of every number).
pub fn to_csv(points: &[Waypoint]) -> String {
    let mut s = String::with_capacity(32 + 120 * points.len());
    s.push_str(CSV_HEADER);
    s.push('\n');
    for p in points {
        let f = p.fields();
        for (j, v) in f.iter().enumerate() {
            let sep = if j + 1 < f.len() { "," } else { "\n" };
            // writing to a String cannot fail
            let _ = write!(s, "{v:?}{sep}");
        }
    }
    s
}
