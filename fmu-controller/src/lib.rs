//! `AerialManipulatorController`: the task-space tracking law of Garofalo, Beck, Ott,
//! eqs (3)–(22), as an FMI 2.0 co-simulation FMU. The law is pure math, testable without
//! FMI: [`reference`] (27)–(33), [`decoupling`] (3)–(7), [`com_control`] (10)–(13),
//! [`attitude`] (14)–(16), [`orientation`] (the end-effector error), [`task_control`]
//! (17)–(20), [`law`] (the assembly (8), (22)), [`robust`] and [`predict`] (beyond the paper).

pub mod attitude;
pub mod com_control;
pub mod decoupling;
pub mod law;
pub mod orientation;
pub mod predict;
pub mod reference;
pub mod robust;
pub mod task;
pub mod task_control;
pub mod types;
pub mod variables;

use dynamics::AerialManipulatorState;
use fmi_export::model_description::{Description, Vr};
use fmi_export::{Context, FmuModel, Logger, Reader, Values, Writer};
use fmu_common::{v3, Commands};
use law::{ControlOutput, Controller, ControllerParams};
use std::path::PathBuf;
use types::*;
use variables::Vrs;

pub const MODEL_IDENTIFIER: &str = "AerialManipulatorController";

/// Largest `robust.lagTimeConstant / robust.sampleTime`.
pub const MAX_LAG_RATIO: f64 = 1e6;

fmi_export::described!(Vrs, identifier: MODEL_IDENTIFIER, description: "Task-space tracking control for underactuated aerial manipulators (Garofalo, Beck, Ott): \
             inertial decoupling, CoM control, geometric attitude control, end-effector pose + q3 task control, \
             eqs (3)-(22), with the reference (27)-(33). Outputs follow the inputs (direct feedthrough); read one step later \
             (Jacobi masters), they are the law for the state predicted to the current time (sampling.predict).", stop: 20.0, step: 1e-3);

fn diag3(v: &Values, vr: Vr) -> M3 {
    M3::from_diagonal(&v3(v, vr))
}

/// Reads and validates the parameters.
pub fn params(v: &Values) -> Result<ControllerParams, String> {
    let r = vrs();
    let lb = v3(v, r.lambda_bar);
    if let Some(k) = (0..3).find(|&k| !(lb[k] > 0.0)) {
        return Err(format!("parameter LambdaBar2[{}] must be > 0, got {}", k + 1, lb[k]));
    }
    let mut p = ControllerParams::default();
    p.com.kx = diag3(v, r.kx);
    p.com.dx = diag3(v, r.dx);
    p.attitude.k_r = v.real[r.k_r as usize];
    p.attitude.k_w = v.real[r.k_w as usize];
    p.attitude.lambda_bar = M3::from_diagonal(&lb);
    p.task.ky = V7::from_column_slice(v.reals(r.ky, 7));
    p.task.kz = M7::from_diagonal(&V7::from_column_slice(v.reals(r.kz, 7)));
    p.limits = fmu_common::read_limits(v, &r.limits)?;
    p.saturate = v.boolean[r.saturate as usize];
    let rp = &mut p.reference;
    rp.center = v3(v, r.ref_center);
    rp.basic_amplitude = v.real[r.ref_basic_amplitude as usize];
    rp.basic_frequency = v.real[r.ref_basic_frequency as usize];
    rp.drift = v.real[r.ref_drift as usize];
    rp.agile_amplitude = v.real[r.ref_agile_amplitude as usize];
    rp.agile_frequency = v.real[r.ref_agile_frequency as usize];
    rp.orientation_amplitude = v.real[r.ref_orientation_amplitude as usize];
    rp.orientation_frequency = v.real[r.ref_orientation_frequency as usize];
    rp.com_offset = v3(v, r.ref_com_offset);
    rp.yaw_rate = v.real[r.ref_yaw_rate as usize];
    p.robust.lag_time_constant = v.real[r.robust_lag as usize];
    p.robust.observer_gain = v.real[r.robust_observer as usize];
    p.sample_time = v.real[r.robust_sample_time as usize];
    // the lag inversion divides by 1 − e^(−h/T): beyond T/h = 1e6 it amplifies a command
    // change more than a million-fold, and at about 1e16 the division is by 0
    if p.robust.lag_time_constant > MAX_LAG_RATIO * p.sample_time {
        return Err(format!(
            "parameter robust.lagTimeConstant = {} s exceeds {MAX_LAG_RATIO:e} x robust.sampleTime ({} s): the lag inversion \
             would amplify command changes more than {MAX_LAG_RATIO:e}-fold",
            p.robust.lag_time_constant, p.sample_time
        ));
    }
    p.predict = v.boolean[r.predict as usize];
    p.predict_max_step = v.real[r.predict_max_step as usize];
    p.correct_prediction = v.boolean[r.correct_prediction as usize];
    p.detect_order = v.boolean[r.detect_order as usize];
    p.cond_max = v.real[r.cond_max as usize];
    p.thrust_floor = v.real[r.thrust_floor as usize];
    Ok(p)
}

/// Builds the controller (robot description, armature, gravity, parameters).
pub fn build_controller(v: &Values, resources: Option<&std::path::Path>) -> Result<(Controller, String), String> {
    let (model, source) = fmu_common::load_robot(v, &vrs().robot, resources)?;
    let p = params(v)?;
    let c = Controller::new(model, p).ok_or("parameter LambdaBar2 is not invertible")?;
    Ok((c, source))
}

/// The measured state from the inputs (`base.R` must be a rotation).
pub fn state(v: &Values) -> Result<AerialManipulatorState, String> {
    vrs().state.read(v)
}

/// Writes every output of one evaluation.
pub fn write_outputs(v: &mut Values, o: &ControlOutput, estimate: &V3) {
    let r = vrs();
    v.set_reals(r.robust_torque_estimate, estimate.as_slice());
    r.commands.write(v, &Commands { thrust: o.thrust, torque: o.torque, tau: o.tau });
    v.real[r.raw_thrust as usize] = o.generalized[2];
    v.set_reals(r.raw_torque, &o.generalized.as_slice()[3..6]);
    v.set_reals(r.raw_tau, &o.generalized.as_slice()[6..13]);
    v.set_reals(r.err_com, o.com.x_err.as_slice());
    v.set_reals(r.err_r, o.attitude.e_r.as_slice());
    v.set_reals(r.err_omega, o.attitude.w_err.as_slice());
    v.set_reals(r.err_y, o.task.y_err.as_slice());
    v.set_reals(r.err_z, o.task.z_err.as_slice());
    v.set_reals(r.err_ee_position, &o.task.y_err.as_slice()[0..3]);
    v.real[r.err_ee_angle as usize] = o.task.orientation.angle;
    // (f64::MAX for a singular J3: an output is never Inf)
    v.real[r.j3_cond as usize] = o.task.cond_j3.min(f64::MAX);
    v.boolean[r.flag_saturated as usize] = o.saturated;
    v.boolean[r.flag_singular as usize] = o.task.singular;
    v.boolean[r.flag_zero_thrust as usize] = o.thrust_guard;
    v.boolean[r.flag_heading as usize] = o.heading_guard;
    v.set_reals(r.ref_ee_position, o.reference.x_ed[0].as_slice());
    v.set_reals(r.ref_ee_r, o.reference.r_ed.transpose().as_slice());
    v.set_reals(r.ref_com_position, o.reference.x_d[0].as_slice());
    v.real[r.ref_yaw as usize] = o.reference.yaw;
}

/// The FMU: the law, evaluated whenever the outputs are read after an input changed or
/// the time advanced, for the state of the time the inputs were set, or predicted from it
/// to the current time (`sampling.predict`).
#[derive(Default)]
pub struct ControllerFmu {
    resources: Option<PathBuf>,
    ctl: Option<Controller>,
    built_from: Option<Values>,
    /// Guards engaged at the last evaluation (a warning starts each episode).
    singular: bool,
    zero_thrust: bool,
    saturated: bool,
    /// The time the robustification's state (actuator model, observer) refers to.
    robust_time: Option<f64>,
    /// The last prediction: the base of the next one while no newer inputs arrive (the
    /// command changed at that point), and the source of the residual when they do.
    predicted: Option<Prediction>,
    /// The generalized acceleration the model lacked over the last predicted interval.
    residual: V13,
    /// The commands of the first evaluation at the latest communication point: what the
    /// plant holds over the step from it, so what a prediction from there assumes. A master
    /// may read the outputs again at the same point after setting the inputs once more (ecos
    /// does, after every exchange): that evaluation reports the law for the state just set
    /// but leaves the issued commands and everything that evolves in time as they were.
    issued: Option<Commands>,
    /// The communication point (after initialization) of the last first evaluation.
    evaluated_at: Option<f64>,
    order: OrderDetector,
    /// Start-up: whether a valid state has arrived, steps since initialization, the start
    /// time, and whether the start state is standing in for the inputs.
    valid_seen: bool,
    steps: u64,
    start_time: f64,
    holding: bool,
}

/// A predicted state: its time, the interval it was predicted over, whether it started
/// from a measured state, and the residual it was predicted with.
#[derive(Clone, Copy, Debug)]
struct Prediction {
    time: f64,
    x: AerialManipulatorState,
    dt: f64,
    from_measured: bool,
    residual: V13,
    /// The command assumed over the interval, as a generalized force `[0, 0, f; μ; τ]`.
    command: V13,
    /// Whether the law was evaluated for it (else it was made only to learn the order).
    used: bool,
}

/// Which interval a master applies the outputs to, told from the measurements: the
/// residual of each prediction regressed on what the command change since it explains.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct OrderDetector {
    /// Σ rᵀg and Σ gᵀg, `r` the residual, `g = M⁻¹ Δu` the acceleration of the command change.
    rg: f64,
    gg: f64,
    samples: u32,
    /// Decided: the outputs act over the step *before* the read (Gauss-Seidel, controller
    /// first): predicting would lead by a step, so the law is evaluated at the inputs' time.
    gauss_seidel: Option<bool>,
}

/// Samples before the order is decided (the first 20 ms at 1 ms).
const ORDER_SAMPLES: u32 = 20;

impl OrderDetector {
    fn coefficient(&self) -> f64 {
        if self.gg > 0.0 {
            self.rg / self.gg
        } else {
            0.0
        }
    }
}

/// The state the law is evaluated for: where it comes from and its time.
struct Base {
    time: f64,
    x: AerialManipulatorState,
    measured: bool,
}

impl ControllerFmu {
    /// The start state: the inputs' start values.
    fn start_state() -> AerialManipulatorState {
        state(&Values::from_table(&Self::description().table)).expect("the inputs' start values are a valid state")
    }

    /// The most recent known state: the prediction made at a later point than the inputs
    /// were set, else the inputs; during start-up, the start state for inputs that are all
    /// zero (bounded by `startup.holdSteps`).
    /// `initialized`: after initialization mode (a valid state before it may be the inputs'
    /// start values that no master set, so it does not end the start-up).
    fn base(&mut self, v: &Values, inputs_time: f64, initialized: bool, log: &Logger) -> Result<Base, String> {
        let measured = state(v);
        if measured.is_ok() && initialized {
            self.valid_seen = true;
        }
        let hold = v.integer[vrs().hold_steps as usize].max(0) as u64;
        if let Some(p) = self.predicted {
            if p.used && p.time > inputs_time && (self.valid_seen || (self.holding && self.steps <= hold)) {
                return Ok(Base { time: p.time, x: p.x, measured: false });
            }
        }
        match measured {
            Ok(x) => {
                if self.holding {
                    log.info(&format!("t = {inputs_time:.3} s: a valid state arrived; the start state no longer stands in"));
                }
                self.holding = false;
                // the measurement of a time that was predicted from a measurement: what the
                // model missed over that interval
                let (correct, detect) = self.ctl.as_ref().map_or((false, false), |c| (c.params.correct_prediction, c.params.detect_order));
                match self.predicted {
                    Some(p) if p.from_measured && p.time == inputs_time => {
                        let r = predict::residual(&p.residual, &x.v, &p.x.v, p.dt);
                        let r = if r.iter().all(|a| a.is_finite()) { r } else { V13::zeros() };
                        self.detect_order(v, &p, &r, log);
                        // used only once the master is known to be Jacobi: in a Gauss-Seidel
                        // master the residual is the command change, and feeding it back
                        // would be unstable
                        let jacobi = self.order.gauss_seidel == Some(false) || !detect;
                        self.residual = if correct && jacobi { r } else { V13::zeros() };
                    }
                    _ => {}
                }
                Ok(Base { time: inputs_time, x, measured: true })
            }
            Err(e) => {
                // all zeros: connections a master zero-initialises before its first exchange
                // (FMPy's simulate_ssp); anything else invalid is an error at once
                let unset = Self::inputs_all_zero(v);
                if self.valid_seen || !unset || hold == 0 || self.steps > hold {
                    return Err(if self.valid_seen || !unset {
                        e
                    } else {
                        format!("{e}: every input is 0 and no valid state arrived within startup.holdSteps = {hold} steps")
                    });
                }
                if !self.holding {
                    log.warning(&format!(
                        "{e}: every input is 0 before the first exchange; the start state (the inputs' start values) \
                         stands in for at most startup.holdSteps = {hold} steps (flag.startupHold)"
                    ));
                }
                self.holding = true;
                Ok(Base { time: self.start_time, x: Self::start_state(), measured: false })
            }
        }
    }

    /// One sample of the order detector (`sampling.detectOrder`): with the residual `r` of
    /// prediction `p` (which assumed the command held before its read) and the command the
    /// read produced, `g = M⁻¹ (u_new − u_assumed)` is what `r` would be if the master had
    /// applied the new command over the interval already (Gauss-Seidel, controller first).
    /// The regression coefficient of `r` on `g` is ≈ 1 then and ≈ 0 for a Jacobi master.
    fn detect_order(&mut self, v: &Values, p: &Prediction, r: &V13, log: &Logger) {
        let Some(ctl) = self.ctl.as_ref() else { return };
        if !ctl.params.detect_order || self.order.gauss_seidel.is_some() {
            return;
        }
        let mut du = self.issued(v).generalized() - p.command;
        // through the actuator model, a command change acts on thrust and body torques only
        // by the lag's mean response over the interval
        let lag = ctl.params.robust.lag_time_constant;
        if lag > 0.0 && ctl.robust.applied.is_some() {
            let phi = 1.0 - lag / p.dt * (1.0 - (-p.dt / lag).exp());
            for k in 2..6 {
                du[k] *= phi;
            }
        }
        let Some(chol) = ctl.data().m.cholesky() else { return };
        let g = chol.solve(&du);
        let (rg, gg) = (r.dot(&g), g.dot(&g));
        if !(rg.is_finite() && gg.is_finite()) {
            return;
        }
        self.order.rg += rg;
        self.order.gg += gg;
        self.order.samples += 1;
        if self.order.samples >= ORDER_SAMPLES && self.order.gg > 0.0 {
            let beta = self.order.coefficient();
            let gs = beta > 0.5;
            self.order.gauss_seidel = Some(gs);
            log.info_with(|| {
                if gs {
                    format!(
                        "the outputs act over the step before they are read (a Gauss-Seidel master, controller first: \
                         regression coefficient {beta:.3}): no prediction, the law is evaluated at the inputs' time"
                    )
                } else {
                    format!(
                        "the outputs act over the step after they are read (a Jacobi master: regression coefficient {beta:.3}): predicting"
                    )
                }
            });
        }
    }

    /// The commands issued at the latest communication point ([`ControllerFmu::issued`]; the
    /// outputs before the first evaluation).
    fn issued(&self, v: &Values) -> Commands {
        self.issued.unwrap_or_else(|| vrs().commands.read(v))
    }

    /// Whether every input is exactly 0.
    fn inputs_all_zero(v: &Values) -> bool {
        let r = vrs();
        r.state.blocks().iter().all(|&(vr, n)| v.reals(vr, n as usize).iter().all(|x| *x == 0.0))
    }

    /// Brings the robustification's state (actuator model, observer) to time `t` under the
    /// command held since its time.
    fn advance_robust(&mut self, t: f64) {
        let ctl = self.ctl.as_mut().expect("controller built at initialization");
        match self.robust_time {
            Some(tr) if t > tr => {
                ctl.advance(t - tr);
                self.robust_time = Some(t);
            }
            Some(_) => {}
            None => self.robust_time = Some(t),
        }
    }

    /// Evaluates the law for the base state, predicted to `t` when asked for. A second
    /// evaluation at the same communication point (the inputs set again after a read) only
    /// reports: what evolves in time (the prediction and its residual, the order detector,
    /// the actuator model and observer, the issued commands) stays as the first left it.
    fn evaluate(&mut self, v: &mut Values, t: f64, inputs_time: f64, initialized: bool, log: &Logger) -> Result<(), String> {
        let repeat = initialized && self.evaluated_at == Some(t);
        let kept = repeat.then(|| (self.predicted, self.residual, self.order, self.robust_time, self.ctl.as_ref().map(|c| c.robust)));
        let result = self.evaluate_once(v, t, inputs_time, initialized, log);
        match kept {
            Some((predicted, residual, order, robust_time, robust)) => {
                self.predicted = predicted;
                self.residual = residual;
                self.order = order;
                self.robust_time = robust_time;
                if let (Some(c), Some(r)) = (self.ctl.as_mut(), robust) {
                    c.robust = r;
                }
            }
            None if result.is_ok() => {
                self.issued = Some(vrs().commands.read(v));
                if initialized {
                    self.evaluated_at = Some(t);
                }
            }
            None => {}
        }
        result
    }

    fn evaluate_once(&mut self, v: &mut Values, t: f64, inputs_time: f64, initialized: bool, log: &Logger) -> Result<(), String> {
        let base = self.base(v, inputs_time, initialized, log)?;
        let ctl = self.ctl.as_ref().expect("controller built at initialization");
        // until the order is known (sampling.detectOrder), the law takes the prediction (right
        // for Jacobi, a step early for Gauss-Seidel) but not its residual; with the actuator
        // model on, whose lag inversion amplifies a step's lead into noise that hides the order,
        // it is evaluated at the inputs' time instead (right for Gauss-Seidel, a step late for
        // Jacobi) and the prediction is made only to learn the order
        let detect = ctl.params.detect_order;
        let undecided = detect && self.order.gauss_seidel.is_none();
        let lag = ctl.params.robust.lag_time_constant > 0.0;
        let predicting = ctl.params.predict && (!detect || self.order.gauss_seidel == Some(false) || (undecided && !lag));
        let probing = ctl.params.predict && undecided && lag && base.measured;
        let (t_law, x) = if (predicting || probing) && t > base.time {
            self.advance_robust(base.time);
            let c = self.issued(v);
            let ctl = self.ctl.as_mut().expect("controller built at initialization");
            let x = ctl
                .predict(&base.x, t - base.time, &c, &self.residual)
                .map_err(|e| format!("at t = {t} s (sampling.predict, from the state of t = {} s): {e}", base.time))?;
            self.predicted = Some(Prediction {
                time: t,
                x,
                dt: t - base.time,
                from_measured: base.measured,
                residual: self.residual,
                command: c.generalized(),
                used: predicting,
            });
            if predicting {
                (t, x)
            } else {
                (base.time, base.x)
            }
        } else {
            (base.time, base.x)
        };
        self.advance_robust(t_law);
        let ctl = self.ctl.as_mut().expect("controller built at initialization");
        let o = ctl.evaluate(t_law, &x).map_err(|e| format!("at t = {t_law} s: {e}"))?;
        if o.task.singular && !self.singular {
            log.warning(&format!("t = {t_law:.3} s: cond(J3) = {:.3e} exceeds guard.condMax; using a damped inverse", o.task.cond_j3));
        }
        if (o.thrust_guard || o.heading_guard) && !self.zero_thrust {
            log.warning(&format!("t = {t_law:.3} s: |f_d| below guard.thrustFloor or heading parallel to thrust; b3d/b2d held"));
        }
        if o.saturated && !self.saturated {
            log.info(&format!("t = {t_law:.3} s: commands saturated to the actuator limits"));
        }
        self.singular = o.task.singular;
        self.zero_thrust = o.thrust_guard || o.heading_guard;
        self.saturated = o.saturated;
        write_outputs(v, &o, &ctl.robust.estimate);
        let r = vrs();
        v.real[r.law_time as usize] = t_law;
        v.real[r.horizon as usize] = t_law - base.time;
        v.boolean[r.flag_startup_hold as usize] = self.holding;
        v.real[r.order_coefficient as usize] = self.order.coefficient();
        v.boolean[r.flag_predicting as usize] = predicting;
        Ok(())
    }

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

    /// A fresh start (initialization mode, or its end).
    fn restart(&mut self, t0: f64) {
        self.robust_time = None;
        self.predicted = None;
        self.residual = V13::zeros();
        self.order = OrderDetector::default();
        self.valid_seen = false;
        self.steps = 0;
        self.start_time = t0;
        self.holding = false;
        self.issued = None;
        self.evaluated_at = None;
        if let Some(c) = self.ctl.as_mut() {
            c.robust = robust::RobustState::default();
        }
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
        self.steps += 1;
        Ok(())
    }

    fn save(&self, w: &mut Writer) {
        w.u8(self.singular as u8);
        w.u8(self.zero_thrust as u8);
        w.u8(self.saturated as u8);
        let s = self.ctl.as_ref().map(|c| c.robust).unwrap_or_default();
        w.u8(s.applied.is_some() as u8);
        w.f64s(&s.applied.unwrap_or([0.0; 4]));
        w.u8(s.p0.is_some() as u8);
        w.f64s(s.p0.unwrap_or_else(V3::zeros).as_slice());
        w.f64s(s.integral.as_slice());
        w.f64s(s.pending_rate.as_slice());
        w.f64s(&s.pending_command);
        w.f64s(s.estimate.as_slice());
        w.u8(self.robust_time.is_some() as u8);
        w.f64(self.robust_time.unwrap_or(0.0));
        let p = self.predicted.unwrap_or(Prediction {
            time: 0.0,
            x: AerialManipulatorState::zero(),
            dt: 0.0,
            from_measured: false,
            residual: V13::zeros(),
            command: V13::zeros(),
            used: false,
        });
        w.u8(self.predicted.is_some() as u8);
        w.f64(p.time);
        w.f64s(p.x.p.as_slice());
        w.f64s(p.x.r.as_slice());
        w.f64s(p.x.q.as_slice());
        w.f64s(p.x.v.as_slice());
        w.f64(p.dt);
        w.u8(p.from_measured as u8);
        w.f64s(p.residual.as_slice());
        w.f64s(p.command.as_slice());
        w.u8(p.used as u8);
        w.f64s(self.residual.as_slice());
        w.f64(self.order.rg);
        w.f64(self.order.gg);
        w.f64(self.order.samples as f64);
        w.u8(match self.order.gauss_seidel {
            None => 0,
            Some(false) => 1,
            Some(true) => 2,
        });
        w.u8(self.valid_seen as u8);
        w.f64(self.steps as f64);
        w.f64(self.start_time);
        w.u8(self.holding as u8);
        w.u8(self.issued.is_some() as u8);
        let c = self.issued.map_or([0.0; 11], |c| std::array::from_fn(|k| c.generalized()[k + 2]));
        w.f64s(&c);
        w.u8(self.evaluated_at.is_some() as u8);
        w.f64(self.evaluated_at.unwrap_or(0.0));
    }

    fn load(&mut self, v: &Values, r: &mut Reader, initialized: bool) -> Result<(), String> {
        self.singular = r.u8()? != 0;
        self.zero_thrust = r.u8()? != 0;
        self.saturated = r.u8()? != 0;
        let mut s = robust::RobustState::default();
        let has_applied = r.u8()? != 0;
        let mut a = [0.0; 4];
        r.f64s(&mut a)?;
        s.applied = has_applied.then_some(a);
        let has_p0 = r.u8()? != 0;
        let mut p0 = V3::zeros();
        r.f64s(p0.as_mut_slice())?;
        s.p0 = has_p0.then_some(p0);
        r.f64s(s.integral.as_mut_slice())?;
        r.f64s(s.pending_rate.as_mut_slice())?;
        r.f64s(&mut s.pending_command)?;
        r.f64s(s.estimate.as_mut_slice())?;
        let has_rt = r.u8()? != 0;
        let rt = r.f64()?;
        self.robust_time = has_rt.then_some(rt);
        let has_pred = r.u8()? != 0;
        let time = r.f64()?;
        let mut x = AerialManipulatorState::zero();
        r.f64s(x.p.as_mut_slice())?;
        r.f64s(x.r.as_mut_slice())?;
        r.f64s(x.q.as_mut_slice())?;
        r.f64s(x.v.as_mut_slice())?;
        let dt = r.f64()?;
        let from_measured = r.u8()? != 0;
        let mut residual = V13::zeros();
        r.f64s(residual.as_mut_slice())?;
        let mut command = V13::zeros();
        r.f64s(command.as_mut_slice())?;
        let used = r.u8()? != 0;
        self.predicted = has_pred.then_some(Prediction { time, x, dt, from_measured, residual, command, used });
        r.f64s(self.residual.as_mut_slice())?;
        self.order.rg = r.f64()?;
        self.order.gg = r.f64()?;
        self.order.samples = r.f64()? as u32;
        self.order.gauss_seidel = match r.u8()? {
            0 => None,
            1 => Some(false),
            _ => Some(true),
        };
        self.valid_seen = r.u8()? != 0;
        self.steps = r.f64()? as u64;
        self.start_time = r.f64()?;
        self.holding = r.u8()? != 0;
        let has_issued = r.u8()? != 0;
        let mut c = [0.0; 11];
        r.f64s(&mut c)?;
        if let Some(k) = c.iter().position(|x| !x.is_finite()) {
            return Err(format!("the FMU state's issued command {k} is {} (not finite)", c[k]));
        }
        self.issued = has_issued.then(|| Commands {
            thrust: c[0],
            torque: V3::new(c[1], c[2], c[3]),
            tau: nalgebra::SVector::<f64, 7>::from_column_slice(&c[4..]),
        });
        let has_eval = r.u8()? != 0;
        let at = r.f64()?;
        self.evaluated_at = has_eval.then_some(at);
        if initialized {
            self.ensure_built(v, None)?;
            if let Some(c) = self.ctl.as_mut() {
                c.robust = s;
            }
        }
        Ok(())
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
