//! `AerialManipulatorController`: the task-space tracking law of Garofalo, Beck, Ott,
//! eqs (3)–(22), as an FMI 2.0 co-simulation FMU. The law is pure math, testable without
//! FMI: [`reference`] (27)–(33), [`decoupling`] (3)–(7), [`com_control`] (10)–(13),
//! [`attitude`] (14)–(16), [`orientation`] (the end-effector error), [`law`] (17)–(22).

pub mod attitude;
pub mod com_control;
pub mod decoupling;
pub mod law;
pub mod orientation;
pub mod reference;
pub mod robust;
pub mod task;
pub mod types;
pub mod variables;

use dynamics::spatial::{Mat3, Vec3};
use dynamics::AerialManipulatorState;
use fmu_common::v3;
use fmi_export::model_description::{Description, Vr};
use fmi_export::{Context, FmuModel, Logger, Reader, Values, Writer};
use law::{ControlOutput, Controller, ControllerParams};
use nalgebra::SVector;
use std::path::PathBuf;
use std::sync::OnceLock;
use types::*;
use variables::Vrs;

pub const MODEL_IDENTIFIER: &str = "AerialManipulatorController";

fn statics() -> &'static (Description, Vrs) {
    static D: OnceLock<(Description, Vrs)> = OnceLock::new();
    D.get_or_init(|| {
        let info = fmi_export::model_info(
            MODEL_IDENTIFIER,
            "AerialManipulatorController",
            "Task-space tracking control for underactuated aerial manipulators (Garofalo, Beck, Ott): \
             inertial decoupling, CoM control, geometric attitude control, end-effector pose + q3 task control, \
             eqs (3)-(22), with the reference (27)-(33). Outputs follow the inputs at the same time (direct feedthrough).",
            20.0,
            1e-3,
        );
        fmu_common::describe(info, variables::table())
    })
}

pub fn vrs() -> &'static Vrs {
    &statics().1
}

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

/// The measured state from the inputs.
pub fn state(v: &Values) -> Result<AerialManipulatorState, String> {
    let r = vrs();
    let rb = fmu_common::m3(v, r.base_r);
    let orth = (rb.transpose() * rb - Mat3::identity()).amax();
    if !(orth <= 1e-6) || !(rb.determinant() > 0.0) {
        return Err(format!("input base.R is not a rotation matrix (max|R^T R - I| = {orth:.2e}, det = {:.4})", rb.determinant()));
    }
    let mut vel = SVector::<f64, 13>::zeros();
    vel.fixed_rows_mut::<3>(0).copy_from(&v3(v, r.base_velocity));
    vel.fixed_rows_mut::<3>(3).copy_from(&v3(v, r.base_omega));
    vel.fixed_rows_mut::<7>(6).copy_from_slice(v.reals(r.qd, 7));
    Ok(AerialManipulatorState { p: Vec3::from(v.array::<3>(r.base_position)), r: rb, q: SVector::from_column_slice(v.reals(r.q, 7)), v: vel })
}

/// Writes every output of one evaluation.
pub fn write_outputs(v: &mut Values, o: &ControlOutput, estimate: &V3) {
    let r = vrs();
    v.set_reals(r.robust_torque_estimate, estimate.as_slice());
    v.real[r.thrust as usize] = o.thrust;
    v.set_reals(r.torque, o.torque.as_slice());
    v.set_reals(r.tau, o.tau.as_slice());
    v.real[r.raw_thrust as usize] = o.generalized[2];
    v.set_reals(r.raw_torque, &o.generalized.as_slice()[3..6]);
    v.set_reals(r.raw_tau, &o.generalized.as_slice()[6..13]);
    v.set_reals(r.err_com, o.com.x_err.as_slice());
    v.set_reals(r.err_r, o.attitude.e_r.as_slice());
    v.set_reals(r.err_omega, o.attitude.w_err.as_slice());
    v.set_reals(r.err_y, o.y_err.as_slice());
    v.set_reals(r.err_z, o.z_err.as_slice());
    v.set_reals(r.err_ee_position, &o.y_err.as_slice()[0..3]);
    v.real[r.err_ee_angle as usize] = o.orientation.angle;
    v.real[r.j3_cond as usize] = o.cond_j3;
    v.boolean[r.flag_saturated as usize] = o.saturated;
    v.boolean[r.flag_singular as usize] = o.singular;
    v.boolean[r.flag_zero_thrust as usize] = o.thrust_guard;
    v.boolean[r.flag_heading as usize] = o.heading_guard;
    v.set_reals(r.ref_ee_position, o.reference.x_ed[0].as_slice());
    v.set_reals(r.ref_ee_r, o.reference.r_ed.transpose().as_slice());
    v.set_reals(r.ref_com_position, o.reference.x_d[0].as_slice());
    v.real[r.ref_yaw as usize] = o.reference.yaw;
}

/// The FMU: the law, evaluated whenever the outputs are read after an input changed.
pub struct ControllerFmu {
    resources: Option<PathBuf>,
    ctl: Option<Controller>,
    built_from: Option<Values>,
    /// Guards engaged at the last evaluation (a warning starts each episode).
    singular: bool,
    zero_thrust: bool,
    saturated: bool,
}

impl ControllerFmu {
    fn evaluate(&mut self, v: &mut Values, t: f64, log: &Logger) -> Result<(), String> {
        let x = state(v)?;
        let ctl = self.ctl.as_mut().expect("controller built at initialization");
        let o = ctl.evaluate(t, &x).map_err(|e| format!("at t = {t} s: {e}"))?;
        if o.singular && !self.singular {
            log.warning(&format!("t = {t:.3} s: cond(J3) = {:.3e} exceeds guard.condMax; using a damped inverse", o.cond_j3));
        }
        if (o.thrust_guard || o.heading_guard) && !self.zero_thrust {
            log.warning(&format!("t = {t:.3} s: |f_d| below guard.thrustFloor or heading parallel to thrust; b3d/b2d held"));
        }
        if o.saturated && !self.saturated {
            log.info(&format!("t = {t:.3} s: commands saturated to the actuator limits"));
        }
        self.singular = o.singular;
        self.zero_thrust = o.thrust_guard || o.heading_guard;
        self.saturated = o.saturated;
        write_outputs(v, &o, &ctl.robust.estimate);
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
}

impl FmuModel for ControllerFmu {
    const OUTPUTS_AFTER_STEP_ARE_LAZY: bool = true;

    fn description() -> &'static Description {
        &statics().0
    }

    fn new(ctx: &Context) -> Result<Self, String> {
        Ok(ControllerFmu { resources: ctx.resources.clone(), ctl: None, built_from: None, singular: false, zero_thrust: false, saturated: false })
    }

    fn exit_initialization(&mut self, v: &mut Values, t0: f64, log: &Logger) -> Result<(), String> {
        self.ensure_built(v, Some(log))?;
        self.evaluate(v, t0, log)
    }

    fn update_outputs(&mut self, v: &mut Values, t: f64, initialized: bool, log: &Logger) -> Result<(), String> {
        // Before initialization ends, any parameter may change between two reads. After it,
        // only tunable ones may, and the controller has none (a test asserts it), so the
        // controller built at fmi2ExitInitializationMode stands: no per-step comparison of
        // the parameters (robotDescription included).
        if !initialized || self.ctl.is_none() {
            self.ensure_built(v, None)?;
        }
        self.evaluate(v, t, log)
    }

    fn do_step(&mut self, _v: &mut Values, _t: f64, h: f64, _log: &Logger) -> Result<(), String> {
        // The paper's law is static in the measured state and time: the outputs at t + h are
        // computed when read, from the inputs set for t + h. Only the (optional)
        // robustification carries state: its actuator model and observer advance here.
        if let Some(c) = self.ctl.as_mut() {
            c.advance(h);
        }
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
