//! `Trajectory`: the reference of the controller (`reference.external = true`) as a source
//! FMU, no inputs. Its outputs are the controller's `traj.*` inputs under the same names
//! (`fmu_common::reference`): the end-effector pose with two derivatives, the CoM to its
//! snap, the heading φ4 and q3 with two derivatives each, analytic at every communication
//! point whatever the step. Modes (`mode`):
//! - 1, `paper`: eqs (27)–(33) with the constants `reference.*` (the controller's names);
//! - 2, `waypoints`: a list of (time, end-effector position, orientation, q3, heading) from
//!   the `waypoint{k}.*` parameters ([`waypoints`]) or a CSV file (`waypoints.file`), joined
//!   by minimum-snap polynomials and exponential coordinates on SO(3) (`trajectory` crate).
//!
//! The outputs are a function of the parameters and the time only: the FMU state is the
//! values (the FMI layer saves them); the trajectory is rebuilt from the parameters.

pub mod waypoints;

use fmi_export::model_description::{variables, Description, Var, Vr};
use fmi_export::{FmuModel, Logger, Reader, Values, Writer};
use fmu_common::reference::{PaperVrs, ReferenceVrs};
use fmu_common::Side;
use std::path::PathBuf;
use trajectory::{ReferenceParams, WaypointTrajectory};
use waypoints::{WaypointVrs, SLOTS};

pub const MODEL_IDENTIFIER: &str = "Trajectory";
/// `mode`: the paper's reference (27)–(33).
pub const MODE_PAPER: i32 = 1;
/// `mode`: a waypoint mission.
pub const MODE_WAYPOINTS: i32 = 2;

variables! {
    /// Value references, in declaration order.
    pub struct Vrs in t {
        /// The reference, as the controller's `traj.*` inputs.
        pub traj: ReferenceVrs = ReferenceVrs::add(&mut t, Side::Output);
        pub segment: Vr = t.add(Var::integer("waypoints.passed").output().describe(
            "Number of waypoints whose time has come (waypoints mode; 0 before the first, the count after the last)"));
        pub mode: Vr = t.add(Var::integer("mode").parameter().min(1.0).max(2.0).start_int(MODE_PAPER).describe(
            "1 = paper: the reference (27)-(33) with the reference.* constants; 2 = waypoints: the waypoint{k}.* \
             parameters or the file waypoints.file, joined by minimum-snap polynomials"));
        /// `reference.*`: the paper's constants (mode 1); `reference.comOffset` is the CoM rule's r_o in mode 2 too.
        pub paper: PaperVrs = PaperVrs::add(&mut t);
        pub file: Vr = t.add(Var::string("waypoints.file").parameter().start_str("").describe(
            "CSV of waypoints (header time,x,y,z,qw,qx,qy,qz,q3,heading; s, m, unit quaternion w first, rad, rad): a path, \
             relative ones from the FMU's resources folder; empty = the waypoint{k}.* parameters"));
        pub count: Vr = t.add(Var::integer("waypoints.count").parameter().min(0.0).max(SLOTS as f64).start_int(0).describe(
            "Number of waypoint{k}.* parameter slots in use (1..count), when waypoints.file is empty"));
        pub slots: [WaypointVrs; SLOTS] = std::array::from_fn(|k| WaypointVrs::add(&mut t, k + 1));
    }
}

fmi_export::described!(Vrs, identifier: MODEL_IDENTIFIER, description: "Reference of the aerial-manipulator controller (its traj.* inputs): \
    the paper's (27)-(33), or waypoint missions joined by minimum-snap polynomials (position and CoM continuous to snap, \
    orientation on SO(3) with continuous angular velocity and acceleration)", stop: 20.0, step: 1e-3);

/// What the outputs follow.
#[derive(Clone, Debug)]
enum Source {
    Paper(ReferenceParams),
    Waypoints(Box<WaypointTrajectory>),
}

#[derive(Default)]
pub struct TrajectoryFmu {
    resources: Option<PathBuf>,
    source: Option<Source>,
    /// The parameters the source was built from.
    built_from: Option<Values>,
}

impl TrajectoryFmu {
    fn build(&mut self, v: &Values) -> Result<(), String> {
        let key = v.parameters_only(&Self::description().table);
        if self.source.is_some() && self.built_from.as_ref() == Some(&key) {
            return Ok(());
        }
        let r = vrs();
        let paper = r.paper.read(v);
        let source = match v.integer[r.mode] {
            MODE_PAPER => Source::Paper(paper),
            MODE_WAYPOINTS => Source::Waypoints(Box::new(waypoints::build(v, self.resources.as_deref(), paper.com_offset)?)),
            m => return Err(format!("mode = {m} is not 1 (paper) or 2 (waypoints)")),
        };
        self.source = Some(source);
        self.built_from = Some(key);
        Ok(())
    }

    /// Writes the outputs of time `t`; an error names the first output that is not finite
    /// (parameters whose products overflow) and leaves the outputs as they were.
    fn write_outputs(&self, v: &mut Values, t: f64) -> Result<(), String> {
        let r = vrs();
        let (sample, passed) = match &self.source {
            Some(Source::Paper(p)) => (p.eval(t), 0),
            Some(Source::Waypoints(w)) => (w.eval(t), w.times().partition_point(|&tk| tk <= t) as i32),
            None => return Ok(()),
        };
        if !sample.is_finite() {
            let mut probe = v.clone();
            r.traj.write(&mut probe, &sample);
            let table = &Self::description().table;
            let bad = r.traj.blocks().iter().flat_map(|&(vr, n)| vr..vr + n).find(|&vr| !probe.real[vr].is_finite());
            let name = bad.and_then(|vr| table.get(vr)).map_or("traj.*", |var| var.name.as_str());
            return Err(format!(
                "at t = {t} s the reference is not finite ({name} = {}): the parameters overflow (mode, reference.*, the waypoints)",
                bad.map_or(f64::NAN, |vr| probe.real[vr])
            ));
        }
        r.traj.write(v, &sample);
        v.integer[r.segment] = passed;
        Ok(())
    }
}

impl FmuModel for TrajectoryFmu {
    fn description() -> &'static Description {
        description()
    }

    fn new(ctx: &fmi_export::Context) -> Result<Self, String> {
        Ok(TrajectoryFmu { resources: ctx.resources.clone(), ..Default::default() })
    }

    fn exit_initialization(&mut self, v: &mut Values, t0: f64, log: &Logger) -> Result<(), String> {
        self.build(v)?;
        match &self.source {
            Some(Source::Waypoints(w)) => {
                let ts = w.times();
                log.info(&format!("{} waypoints from t = {} s to t = {} s", ts.len(), ts[0], ts[ts.len() - 1]));
            }
            _ => log.info("the paper's reference (27)-(33)"),
        }
        self.write_outputs(v, t0)
    }

    fn update_outputs(&mut self, v: &mut Values, t: f64, _inputs_time: f64, initialized: bool, _log: &Logger) -> Result<(), String> {
        // in initialization mode too: from the parameters as they are now, at the start time
        if !initialized {
            self.build(v)?;
        }
        self.write_outputs(v, t)
    }

    fn do_step(&mut self, v: &mut Values, t: f64, h: f64, _log: &Logger) -> Result<(), String> {
        self.write_outputs(v, t + h)
    }

    fn save(&self, _w: &mut Writer) {}

    fn load(&mut self, v: &Values, _r: &mut Reader, _initialized: bool) -> Result<(), String> {
        // from the restored parameters (rebuilt only when they differ from the current ones)
        self.build(v)
    }
}

fmi_export::export_fmu!(TrajectoryFmu);

#[cfg(test)]
mod tests {
    use super::*;

    /// The fuzz suite's finding (seeds 7244, 7751 with FUZZ_SEED=7000): constants whose
    /// products overflow gave NaN outputs with fmi2OK. The ranges now refuse such constants
    /// at the set; behind them, a reference that is not finite is an error naming the output.
    #[test]
    fn a_reference_that_is_not_finite_is_an_error_naming_the_output() {
        let mut v = Values::from_table(&TrajectoryFmu::description().table);
        let before = v.clone();
        let p = ReferenceParams { agile_amplitude: 1e308, agile_frequency: 1e3, ..Default::default() };
        let fmu = TrajectoryFmu { source: Some(Source::Paper(p)), ..Default::default() };
        let e = fmu.write_outputs(&mut v, 0.3).unwrap_err();
        assert!(e.contains("traj.ee.") && e.contains("not finite") && e.contains("t = 0.3 s"), "{e}");
        assert_eq!(v, before, "the outputs stay as they were");
        // within the declared ranges the extremes stay finite
        let p = ReferenceParams {
            agile_amplitude: fmu_common::reference::LENGTH_BOUND,
            agile_frequency: fmu_common::reference::RATE_BOUND,
            basic_amplitude: fmu_common::reference::LENGTH_BOUND,
            basic_frequency: fmu_common::reference::RATE_BOUND,
            orientation_amplitude: fmu_common::reference::ANGLE_BOUND,
            orientation_frequency: fmu_common::reference::RATE_BOUND,
            yaw_rate: fmu_common::reference::RATE_BOUND,
            ..Default::default()
        };
        let fmu = TrajectoryFmu { source: Some(Source::Paper(p)), ..Default::default() };
        fmu.write_outputs(&mut v, 1e6).unwrap();
    }
}
