//! The trait a model implements to become an FMI 2.0 co-simulation FMU.

use crate::logger::Logger;
use crate::values::{Reader, Values, Writer};
use model_description::Description;
use std::path::PathBuf;

/// What the model learns at instantiation.
#[derive(Clone, Debug)]
pub struct Context {
    pub instance_name: String,
    /// `fmuResourceLocation` as a path (the unpacked `resources/` folder): `None` only when
    /// the importer gave no location (NULL or empty). A location that is given is always
    /// `Some`: the decoded path (`crate::uri`; it may not exist), or the location as given
    /// when it is not a local `file:` URI (a warning was logged). A model that needs a file
    /// from it fails naming that path; it never falls back to something compiled in.
    pub resources: Option<PathBuf>,
}

/// A co-simulation model. The FMI layer owns the [`Values`] (indexed by value reference,
/// start values from the table), validates every call and argument, and calls these hooks
/// in the order the FMI 2.0 state machine allows. An `Err(message)` becomes `fmi2Error`
/// with the message logged (name the offending variable in it).
pub trait FmuModel: Sized + Send + 'static {
    /// The static description: identifiers, variable table, GUID.
    fn description() -> &'static Description;

    /// `true` for a model whose outputs follow from its inputs at the current time (a
    /// controller): `do_step` only advances time, and the outputs are recomputed lazily by
    /// [`FmuModel::update_outputs`] when next read.
    const OUTPUTS_AFTER_STEP_ARE_LAZY: bool = false;

    /// A fresh model (fmi2Instantiate, fmi2Reset). Heavy set-up that depends on parameters
    /// belongs in [`FmuModel::exit_initialization`].
    fn new(ctx: &Context) -> Result<Self, String>;

    /// fmi2ExitInitializationMode: validate parameters, build the state, write the outputs.
    fn exit_initialization(&mut self, v: &mut Values, t0: f64, log: &Logger) -> Result<(), String>;

    /// Outputs from the current state and inputs (direct feedthrough), called lazily before
    /// a get when inputs or parameters changed (or, for lazy models, after a step).
    /// `t` is the current communication point, `inputs_time` the point at which an input
    /// was last set (`< t` when a master reads after stepping, as FMI 2.0 §4.2.4 makes
    /// conforming masters do). `initialized` is false in initialization mode.
    fn update_outputs(&mut self, v: &mut Values, t: f64, inputs_time: f64, initialized: bool, log: &Logger) -> Result<(), String>;

    /// Before fmi2DoStep: `Err(message)` when a step of length `h` would exceed the model's
    /// documented work bound; the step then returns fmi2Discard with the message and
    /// computes nothing (every call bounded in time, whatever its arguments).
    fn check_step(&self, _v: &Values, _h: f64) -> Result<(), String> {
        Ok(())
    }

    /// fmi2DoStep: advance from `t` to `t + h` with the inputs held; write the outputs.
    fn do_step(&mut self, v: &mut Values, t: f64, h: f64, log: &Logger) -> Result<(), String>;

    /// The model's own state for FMU states (the values are saved by the layer).
    fn save(&self, w: &mut Writer);

    /// Restores what [`FmuModel::save`] wrote (`initialized` tells whether the saved
    /// instance had left initialization mode).
    fn load(&mut self, v: &Values, r: &mut Reader, initialized: bool) -> Result<(), String>;
}
