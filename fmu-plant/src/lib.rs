//! `AerialManipulatorPlant`: the FMI 2.0 co-simulation FMU of the helicopter + LWR
//! floating-base dynamics. The physics is [`plant`] (no FMI); [`variables`] is the table;
//! this file maps values to the plant and back.

pub mod plant;
pub mod variables;

use dynamics::AerialManipulatorState;
use fmi_export::model_description::Description;
use fmi_export::{Context, FmuModel, Logger, Reader, Values, Writer};
use fmu_common::persist::Persist;
use fmu_common::{m3, put3, put_m3, v3};
use nalgebra::SVector;
use plant::{Clamped, Inputs, Plant, PlantParams, Rotor};
use std::path::PathBuf;
use variables::Vrs;

pub const MODEL_IDENTIFIER: &str = "AerialManipulatorPlant";

fmi_export::described!(Vrs, identifier: MODEL_IDENTIFIER, description: "Helicopter carrying a 7-DoF KUKA LWR 4+: floating-base rigid-body dynamics (world-frame ABA), \
             RK4 on SE(3) x R^7, thrust/torque/joint-torque inputs clamped to Table I, external wrenches, \
             optional rotor gyroscope (Garofalo, Beck, Ott)", stop: 20.0, step: 1e-3);

/// Reads the inputs.
pub fn inputs(v: &Values) -> Inputs {
    let r = vrs();
    let c = r.commands.read(v);
    Inputs {
        thrust: c.thrust,
        torque: c.torque,
        tau: c.tau,
        base_force: v3(v, r.base_force),
        base_moment: v3(v, r.base_moment),
        ee_force: v3(v, r.ee_force),
        ee_moment: v3(v, r.ee_moment),
        payload_mass: v.real[r.payload_mass],
        payload_com: v3(v, r.payload_com),
    }
}

/// Builds the plant from the parameters, validating them.
pub fn build_plant(v: &Values, resources: Option<&std::path::Path>) -> Result<(Plant, String), String> {
    let r = vrs();
    let (model, source) = fmu_common::load_robot(v, &r.robot, resources)?;
    let rb = m3(v, r.base0_r);
    fmu_common::check_rotation("parameter base0.R", &rb)?;
    let limits = fmu_common::read_limits(v, &r.limits)?;
    let mut rotors = Vec::new();
    if v.boolean[r.gyroscope] {
        for k in 0..2 {
            let axis = v3(v, r.rotor_axis[k]);
            if !(axis.norm() > 1e-9) {
                return Err(format!("parameter rotor{}.axis is zero", k + 1));
            }
            rotors.push(Rotor { inertia: v.real[r.rotor_inertia[k]], speed: v.real[r.rotor_speed[k]], axis: axis.normalize() });
        }
    }
    let lag: [f64; 4] = std::array::from_fn(|k| if k == 0 { v.real[r.lag_thrust] } else { v.reals(r.lag_torque, 3)[k - 1] });
    let params = PlantParams { limits, rotors, max_step: v.real[r.max_step], substeps: v.integer[r.substeps] as usize, lag };
    let mut v0 = SVector::<f64, 13>::zeros();
    v0.fixed_rows_mut::<3>(0).copy_from(&v3(v, r.base0_velocity));
    v0.fixed_rows_mut::<3>(3).copy_from(&v3(v, r.base0_omega));
    v0.fixed_rows_mut::<7>(6).copy_from_slice(v.reals(r.qd0, 7));
    let x0 = AerialManipulatorState {
        p: v3(v, r.base0_position),
        r: dynamics::lie::orthonormalize(&rb),
        q: SVector::from_column_slice(v.reals(r.q0, 7)),
        v: v0,
    };
    let mut plant = Plant::new(model, params, x0);
    let u = inputs(v);
    plant.set_payload(u.payload_mass, &u.payload_com)?;
    Ok((plant, source))
}

/// The parameter values a plant was built from (to reuse it when an FMU state with the
/// same parameters is restored).
fn parameter_key(v: &Values) -> Values {
    v.parameters_only(&PlantFmu::description().table)
}

/// The FMU: the plant plus the bookkeeping of flags and warning episodes.
#[derive(Default)]
pub struct PlantFmu {
    resources: Option<PathBuf>,
    plant: Option<Plant>,
    built_from: Option<Values>,
    /// Joints currently outside their limits (a warning is logged when an episode starts).
    outside: [bool; 7],
    clamped: Clamped,
    /// `jointLimit.stepWarning`: a joint-limit episode makes the call return fmi2Warning.
    limit_status: bool,
}

impl PlantFmu {
    fn plant(&mut self) -> &mut Plant {
        self.plant.as_mut().expect("plant built at initialization")
    }

    /// Writes the applied inputs (clamped, lagged channels from the lag's state) and the
    /// clamp flags.
    fn write_applied(&mut self, v: &mut Values) {
        let r = vrs();
        let (a, c) = self.plant().applied(&inputs(v));
        v.real[r.applied_thrust] = a.thrust;
        put3(v, r.applied_torque, &a.torque);
        v.reals_mut(r.applied_tau, 7).copy_from_slice(a.tau.as_slice());
        v.boolean[r.clamp_thrust] = c.thrust;
        v.boolean[r.clamp_torque] = c.torque;
        v.boolean[r.clamp_tau] = c.tau;
    }

    /// Writes every output of the current state.
    fn write_state(&mut self, v: &mut Values) {
        let r = vrs();
        let o = self.plant().outputs();
        let x = self.plant().x;
        r.state.write(v, &x);
        put3(v, r.com_position, &o.com);
        put3(v, r.com_velocity, &o.com_velocity);
        put3(v, r.ee_position, &o.ee_position);
        put_m3(v, r.ee_r, &o.ee_r);
        v.real[r.energy] = o.energy;
        let viol = self.plant().joint_limit_violations();
        for (vr, b) in (r.joint_limit..).zip(viol) {
            v.boolean[vr] = b;
        }
        self.write_applied(v);
    }

    fn report(&mut self, t: f64, clamped: Clamped, log: &Logger) {
        let viol = self.plant().joint_limit_violations();
        for k in 0..7 {
            if viol[k] && !self.outside[k] {
                let status = self.limit_status;
                let p = self.plant();
                let b = &p.model.bodies[k];
                let msg = format!(
                    "joint {} (q[{}]) = {:.1} deg left its limits [{:.0}, {:.0}] deg at t = {t:.3} s (reported, not enforced)",
                    b.joint_name,
                    k + 1,
                    p.x.q[k].to_degrees(),
                    b.lower.to_degrees(),
                    b.upper.to_degrees()
                );
                // logged as a warning either way; the call's status only when asked for
                if status {
                    log.warning(&msg);
                } else {
                    log.warning_logged(&msg);
                }
            }
        }
        self.outside = viol;
        let was = self.clamped;
        for (now, before, what) in
            [(clamped.thrust, was.thrust, "thrust"), (clamped.torque, was.torque, "torque"), (clamped.tau, was.tau, "tau")]
        {
            if now && !before {
                log.info(&format!("input {what} clamped to its limits from t = {t:.3} s"));
            }
        }
        self.clamped = clamped;
    }
}

impl FmuModel for PlantFmu {
    fn description() -> &'static Description {
        description()
    }

    fn new(ctx: &Context) -> Result<Self, String> {
        Ok(PlantFmu { resources: ctx.resources.clone(), ..Default::default() })
    }

    fn exit_initialization(&mut self, v: &mut Values, t0: f64, log: &Logger) -> Result<(), String> {
        let (plant, source) = build_plant(v, self.resources.as_deref())?;
        let lag = if plant.has_lag() {
            let t = plant.params.lag;
            format!("T = {} s (thrust), [{}, {}, {}] s (torques), from the first step's inputs", t[0], t[1], t[2], t[3])
        } else {
            "off".into()
        };
        log.info(&format!(
            "robot '{}' from {source}: {} joints, total mass {:.3} kg, gyroscope {}, actuator lag {lag}",
            plant.model.name,
            plant.model.bodies.len(),
            plant.model.total_mass,
            if plant.params.rotors.is_empty() { "off" } else { "on" }
        ));
        self.plant = Some(plant);
        self.built_from = Some(parameter_key(v));
        self.outside = [false; 7];
        self.limit_status = v.boolean[vrs().joint_limit_warning];
        let clamped = self.plant().clamp(&inputs(v)).1;
        self.report(t0, clamped, log);
        self.write_state(v);
        Ok(())
    }

    fn update_outputs(&mut self, v: &mut Values, _t: f64, _inputs_time: f64, initialized: bool, _log: &Logger) -> Result<(), String> {
        if !initialized {
            // initial unknowns: from the parameters as they are now
            self.plant = Some(build_plant(v, self.resources.as_deref())?.0);
            self.write_state(v);
            self.plant = None;
        } else {
            self.write_applied(v);
        }
        Ok(())
    }

    fn check_step(&self, _v: &Values, h: f64) -> Result<(), String> {
        let n = self.plant.as_ref().map_or(1.0, |p| p.substeps(h));
        if n > plant::MAX_SUBSTEPS {
            return Err(format!(
                "a step of {h} s takes {n:.0} RK4 substeps of at most integrator.maxStep, more than the bound of {:.0}: \
                 take shorter communication steps or raise integrator.maxStep",
                plant::MAX_SUBSTEPS
            ));
        }
        Ok(())
    }

    fn do_step(&mut self, v: &mut Values, t: f64, h: f64, log: &Logger) -> Result<(), String> {
        let u = inputs(v);
        let clamped = self.plant().step(&u, h).map_err(|e| format!("at t = {t} s: {e}"))?;
        self.report(t + h, clamped, log);
        self.write_state(v);
        Ok(())
    }

    fn save(&self, w: &mut Writer) {
        let plant = self.plant.as_ref().map(|p| Integrated { x: p.x, lag: p.lag });
        Saved { plant, outside: self.outside, clamped: self.clamped }.save(w);
    }

    fn load(&mut self, v: &Values, r: &mut Reader, initialized: bool) -> Result<(), String> {
        let Saved { plant, outside, clamped } = Saved::load(r)?;
        if let Some(Integrated { x, lag }) = plant {
            if let Some(y) = lag {
                if let Some(k) = y.iter().position(|x| !x.is_finite()) {
                    let name = ["applied.thrust", "applied.torque[1]", "applied.torque[2]", "applied.torque[3]"][k];
                    return Err(format!("the FMU state's actuator lag state {name} = {} is not finite", y[k]));
                }
            }
            // the parameters in the saved values define the plant
            let key = parameter_key(v);
            if self.plant.is_none() || self.built_from.as_ref() != Some(&key) {
                self.plant = Some(build_plant(v, self.resources.as_deref())?.0);
                self.built_from = Some(key);
            }
            self.plant().x = x;
            self.plant().lag = lag;
            self.limit_status = v.boolean[vrs().joint_limit_warning];
        } else if initialized {
            return Err("the FMU state of an initialized instance holds no plant state".into());
        } else {
            self.plant = None;
        }
        self.outside = outside;
        self.clamped = clamped;
        Ok(())
    }
}

/// The plant's part of an FMU state, in this order (the layer saves the values).
struct Saved {
    /// The integrated state, once the plant is built.
    plant: Option<Integrated>,
    outside: [bool; 7],
    clamped: Clamped,
}

/// What the plant integrates: its state and the actuator lag's.
struct Integrated {
    x: AerialManipulatorState,
    lag: Option<[f64; 4]>,
}

fmu_common::persist!(Saved { plant, outside, clamped });
fmu_common::persist!(Integrated { x, lag });
fmu_common::persist!(Clamped { thrust, torque, tau });

fmi_export::export_fmu!(PlantFmu);
