//! `AerialManipulatorController`: the task-space tracking law of Garofalo, Beck, Ott,
//! eqs (3)–(22), as an FMI 2.0 co-simulation FMU. The law is pure math, testable without
//! FMI (the reference (27)–(33) in the `trajectory` crate): [`decoupling`] (3)–(7), [`com_control`] (10)–(13),
//! [`attitude`] (14)–(16), [`orientation`] (the end-effector error), [`task_control`]
//! (17)–(20), [`law`] (the assembly (8), (22)), [`robust`] and [`predict`] (beyond the paper).
//! The FMU around it, one concern a file: [`variables`] (the table), [`values`] (values ↔
//! parameters, state and outputs), `sampling.rs` (the state the law is evaluated for: inputs,
//! prediction, start-up), `order.rs` (Jacobi or Gauss-Seidel, from the first predictions),
//! `fmu_state.rs` (the FMU state), and here the [`FmuModel`] hooks.

pub mod attitude;
pub mod com_control;
pub mod decoupling;
mod fmu_state;
pub mod law;
mod order;
pub mod orientation;
pub mod predict;
pub mod robust;
mod sampling;
pub mod task;
pub mod task_control;
pub mod types;
pub mod values;
pub mod variables;

use fmi_export::model_description::Description;
use fmi_export::{Context, FmuModel, Logger, Reader, Values, Writer};
use law::Controller;
use sampling::{Guards, Sampling};
use std::path::PathBuf;
pub use values::{build_controller, params, state, write_outputs, MAX_LAG_RATIO};
use variables::Vrs;

pub const MODEL_IDENTIFIER: &str = "AerialManipulatorController";

fmi_export::described!(Vrs, identifier: MODEL_IDENTIFIER, description: "Task-space tracking control for underactuated aerial manipulators (Garofalo, Beck, Ott): \
             inertial decoupling, CoM control, geometric attitude control, end-effector pose + q3 task control, \
             eqs (3)-(22), with the reference (27)-(33). Outputs follow the inputs (direct feedthrough); read one step later \
             (Jacobi masters), they are the law for the state predicted to the current time (sampling.predict).", stop: 20.0, step: 1e-3);

/// The FMU: the law, evaluated whenever the outputs are read after an input changed or
/// the time advanced, for the state of the time the inputs were set, or predicted from it
/// to the current time (`sampling.predict`).
#[derive(Default)]
pub struct ControllerFmu {
    resources: Option<PathBuf>,
    ctl: Option<Controller>,
    built_from: Option<Values>,
    guards: Guards,
    /// What evolves in time (`sampling.rs`).
    s: Sampling,
}

impl ControllerFmu {
    fn ensure_built(&mut self, v: &Values, log: Option<&Logger>) -> Result<(), String> {
        let key = v.parameters_only(&Self::description().table);
        if self.ctl.is_none() || self.built_from.as_ref() != Some(&key) {
            let (c, source) = build_controller(v, self.resources.as_deref())?;
            if let Some(log) = log {
                log.info(&format!("controller for '{}' from {source}, total mass {:.3} kg", c.model.name, c.model.total_mass));
            }
            self.ctl = Some(c);
            self.built_from = Some(key);
        }
        Ok(())
    }
}

impl FmuModel for ControllerFmu {
    const OUTPUTS_AFTER_STEP_ARE_LAZY: bool = true;

    fn description() -> &'static Description {
        description()
    }

    fn new(ctx: &Context) -> Result<Self, String> {
        Ok(ControllerFmu { resources: ctx.resources.clone(), ..Default::default() })
    }

    fn exit_initialization(&mut self, v: &mut Values, t0: f64, log: &Logger) -> Result<(), String> {
        self.ensure_built(v, Some(log))?;
        self.restart(t0);
        self.evaluate(v, t0, t0, false, log)
    }

    fn update_outputs(&mut self, v: &mut Values, t: f64, inputs_time: f64, initialized: bool, log: &Logger) -> Result<(), String> {
        // Before initialization ends, any parameter may change between two reads. After it,
        // only tunable ones may, and the controller has none (a test asserts it), so the
        // controller built at fmi2ExitInitializationMode stands: no per-step comparison of
        // the parameters (robotDescription included).
        if !initialized || self.ctl.is_none() {
            self.ensure_built(v, None)?;
            self.restart(t);
        }
        self.evaluate(v, t, inputs_time, initialized, log)
    }

    fn do_step(&mut self, _v: &mut Values, _t: f64, _h: f64, _log: &Logger) -> Result<(), String> {
        // The law is static in the measured state and time: the outputs at t + h are
        // computed when read, for the inputs' state and time or predicted from them to
        // t + h. The robustification's state advances then, too, over the held command.
        self.s.steps += 1;
        Ok(())
    }

    fn save(&self, w: &mut Writer) {
        self.save_state(w);
    }

    fn load(&mut self, v: &Values, r: &mut Reader, initialized: bool) -> Result<(), String> {
        self.load_state(v, r, initialized)
    }
}

fmi_export::export_fmu!(ControllerFmu);

#[cfg(test)]
mod tests {
    use fmi_export::model_description::{Causality, Variability};

    /// `update_outputs` keeps the controller built at initialization, which is right only
    /// while no parameter can change after it.
    #[test]
    fn no_parameter_is_tunable() {
        let d = <super::ControllerFmu as fmi_export::FmuModel>::description();
        let tunable: Vec<_> = d
            .table
            .vars
            .iter()
            .filter(|v| v.causality == Causality::Parameter && v.variability == Variability::Tunable)
            .map(|v| v.name.clone())
            .collect();
        assert!(tunable.is_empty(), "tunable parameters {tunable:?}: rebuild the controller when they change");
    }
}
