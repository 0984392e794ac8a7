//! The plant's simulation, without FMI: input clamping to the actuator limits, the
//! first-order actuator lag on thrust and body torques, the rotor gyroscope, external
//! wrenches, fixed-step RK4 on SE(3) × R⁷ over a held input, and the derived outputs.

use dynamics::spatial::{Mat3, Vec3};
use dynamics::*;
use nalgebra::SVector;

pub type V7 = SVector<f64, 7>;
pub type V13 = SVector<f64, 13>;

/// Table I limits.
pub use dynamics::scenario::Limits;

/// A rotor spinning at constant speed about a body-fixed axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rotor {
    /// Spin inertia, kg m².
    pub inertia: f64,
    /// Spin speed, rad/s (sign = direction about `axis`).
    pub speed: f64,
    /// Unit spin axis, body frame.
    pub axis: Vec3,
}

impl Rotor {
    /// Angular momentum in the body frame.
    pub fn momentum(&self) -> Vec3 {
        self.axis * (self.inertia * self.speed)
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct PlantParams {
    pub limits: Limits,
    /// Rotors whose gyroscopic torque `−ω_b × Σ h_i` acts on the base (empty = off).
    pub rotors: Vec<Rotor>,
    /// Largest RK4 substep, s; a communication step h is split into
    /// `max(substeps, ceil(h / max_step))` equal substeps.
    pub max_step: f64,
    pub substeps: usize,
    /// Time constants `T` of the first-order actuator lag `T ẏ = u − y` on the thrust and
    /// the three body torques (in that order), s; 0: that channel has no lag.
    pub lag: [f64; 4],
}

impl Default for PlantParams {
    fn default() -> Self {
        PlantParams { limits: Limits::default(), rotors: Vec::new(), max_step: 1e-3, substeps: 1, lag: [0.0; 4] }
    }
}

/// The first-order lag `T ẏ = u − y` of one channel under a held `u`, in closed form:
/// `y(τ) = u + (y₀ − u) e^(−τ/T)` (`T = 0`: `y = u`).
pub fn lag_value(y0: f64, u: f64, time_constant: f64, tau: f64) -> f64 {
    if time_constant > 0.0 {
        u + (y0 - u) * (-tau / time_constant).exp()
    } else {
        u
    }
}

/// The inputs, held over a communication step (wrenches in the world frame).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Inputs {
    pub thrust: f64,
    pub torque: Vec3,
    pub tau: V7,
    pub base_force: Vec3,
    pub base_moment: Vec3,
    pub ee_force: Vec3,
    pub ee_moment: Vec3,
    /// A point mass held rigidly at the end-effector: kg, and m in the end-effector frame.
    pub payload_mass: f64,
    pub payload_com: Vec3,
}

pub use fmu_common::{PAYLOAD_MASS_MAX, PAYLOAD_OFFSET_MAX};

/// Which inputs the limits clamped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Clamped {
    pub thrust: bool,
    pub torque: bool,
    pub tau: bool,
}

/// Derived outputs of a state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outputs {
    pub com: Vec3,
    pub com_velocity: Vec3,
    pub ee_position: Vec3,
    pub ee_r: Mat3,
    pub energy: f64,
}

/// Most RK4 substeps one communication step may take: a longer step is refused
/// (fmi2Discard), never computed for minutes.
pub use dynamics::rk4::MAX_SUBSTEPS;

pub struct Plant {
    /// The robot as it is now (with the payload); `nominal` without it.
    pub model: AerialManipulator,
    nominal: AerialManipulator,
    /// The payload `model` carries: mass (kg), offset (m, end-effector frame).
    payload: (f64, Vec3),
    data: Box<AerialManipulatorData>,
    pub params: PlantParams,
    pub x: AerialManipulatorState,
    /// The actuator lag's state: the thrust and body torques acting on the base now (the
    /// lagged, clamped commands); `None` until the first step, which starts it at that step's
    /// clamped inputs (trimmed actuators).
    pub lag: Option<[f64; 4]>,
    /// Net rotor angular momentum in the body frame.
    rotor_momentum: Vec3,
    /// The state whose kinematics (forward_kinematics_no_derivatives) `data` holds, if any:
    /// the outputs' kinematics at the end of a step are the first RK4 stage's of the next.
    kinematics_at: Option<AerialManipulatorState>,
}

/// `−ω_b × h` for the net rotor momentum `h` (body frame).
fn gyroscopic_torque(omega_b: &Vec3, h: &Vec3) -> Vec3 {
    -omega_b.cross(h)
}

fn clamp(x: f64, lo: f64, hi: f64, hit: &mut bool) -> f64 {
    if x < lo {
        *hit = true;
        lo
    } else if x > hi {
        *hit = true;
        hi
    } else {
        x
    }
}

impl Plant {
    pub fn new(model: AerialManipulator, params: PlantParams, x0: AerialManipulatorState) -> Self {
        let data = Box::new(AerialManipulatorData::new(&model));
        let rotor_momentum = params.rotors.iter().map(Rotor::momentum).sum();
        let nominal = model.clone();
        Plant { model, nominal, payload: (0.0, Vec3::zeros()), data, params, x: x0, lag: None, rotor_momentum, kinematics_at: None }
    }

    /// Holds a payload of `mass` (kg) at `com` (m, end-effector frame) from now on, in place
    /// of the last one (the generalized velocities are kept: the impulse of a grasp is not
    /// modelled). Validated: mass in [0, PAYLOAD_MASS_MAX], |com| ≤ PAYLOAD_OFFSET_MAX.
    pub fn set_payload(&mut self, mass: f64, com: &Vec3) -> Result<(), String> {
        if !(0.0..=PAYLOAD_MASS_MAX).contains(&mass) {
            return Err(format!("input payload.mass = {mass} kg is outside [0, {PAYLOAD_MASS_MAX}] kg"));
        }
        if !(com.norm() <= PAYLOAD_OFFSET_MAX) {
            return Err(format!(
                "input payload.com is {:.4} m from the end-effector point, more than {PAYLOAD_OFFSET_MAX} m (a payload held at the end-effector)",
                com.norm()
            ));
        }
        if (mass, *com) != self.payload {
            let ee = self.nominal.ee;
            self.model.set_point_mass(&self.nominal, ee, mass, com);
            self.payload = (mass, *com);
            // the kinematics in `data` hold the bodies' world-frame inertias: recompute them
            self.kinematics_at = None;
        }
        Ok(())
    }

    /// Whether any channel has an actuator lag.
    pub fn has_lag(&self) -> bool {
        self.params.lag.iter().any(|&t| t > 0.0)
    }

    /// The inputs as they act on the plant now: clamped, and for the lagged channels the
    /// lag's state (before the first step: the clamped input, where the lag will start).
    pub fn applied(&self, u: &Inputs) -> (Inputs, Clamped) {
        let (mut a, c) = self.clamp(u);
        if let Some(y) = self.lag {
            let t = &self.params.lag;
            if t[0] > 0.0 {
                a.thrust = y[0];
            }
            for k in 0..3 {
                if t[1 + k] > 0.0 {
                    a.torque[k] = y[1 + k];
                }
            }
        }
        (a, c)
    }

    /// The inputs clamped to the limits, and which were clamped.
    pub fn clamp(&self, u: &Inputs) -> (Inputs, Clamped) {
        let l = &self.params.limits;
        let mut c = Clamped::default();
        let mut a = *u;
        a.thrust = clamp(u.thrust, l.thrust_min, l.thrust_max, &mut c.thrust);
        for k in 0..3 {
            a.torque[k] = clamp(u.torque[k], -l.torque[k], l.torque[k], &mut c.torque);
        }
        for k in 0..7 {
            a.tau[k] = clamp(u.tau[k], -l.tau[k], l.tau[k], &mut c.tau);
        }
        (a, c)
    }

    /// Gyroscopic torque of the rotors on the base, body frame: `−ω_b × Σ h_i`.
    pub fn gyroscopic_torque(&self, omega_b: &Vec3) -> Vec3 {
        gyroscopic_torque(omega_b, &self.rotor_momentum)
    }

    /// `v̇` at stage state `x` for applied (already clamped) inputs.
    fn accel(
        model: &AerialManipulator,
        data: &mut AerialManipulatorData,
        rotor_momentum: &Vec3,
        x: &AerialManipulatorState,
        a: &Inputs,
        kinematics_current: bool,
    ) -> Result<V13, SingularMassMatrix> {
        if !kinematics_current {
            dynamics::kinematics::forward_kinematics_no_derivatives(model, data, x);
        }
        let mut tau = V13::zeros();
        tau[2] = a.thrust; // body z force
        let gyro = gyroscopic_torque(&x.omega_b(), rotor_momentum);
        for k in 0..3 {
            tau[3 + k] = a.torque[k] + gyro[k];
        }
        tau.fixed_rows_mut::<7>(6).copy_from(&a.tau);
        let base = Wrench { body: BodyRef::Base, point: x.p, force: a.base_force, moment: a.base_moment };
        let ee = ee_wrench(model, data, a.ee_force, a.ee_moment);
        aba_after_kinematics(model, data, &tau, &[base.to_body_force(), ee.to_body_force()])
    }

    /// The number of RK4 substeps a step of length `h` takes.
    pub fn substeps(&self, h: f64) -> f64 {
        dynamics::rk4::substeps(h, self.params.max_step, self.params.substeps as f64)
    }

    /// Advances by `h` with the inputs held (clamped first). Returns which were clamped.
    ///
    /// With an actuator lag, the lagged channels act on the base as the lag's exact
    /// trajectory under the held (clamped) input, `y(τ) = u + (y₀ − u) e^(−τ/T)`, evaluated at
    /// every RK4 stage's time: the lag is part of the continuous dynamics, not a mean over the
    /// step, and its state at the end of the step is exact.
    pub fn step(&mut self, u: &Inputs, h: f64) -> Result<Clamped, String> {
        self.set_payload(u.payload_mass, &u.payload_com)?;
        let (a, clamped) = self.clamp(u);
        let n = self.substeps(h) as usize;
        let dt = h / n as f64;
        let target = [a.thrust, a.torque[0], a.torque[1], a.torque[2]];
        let y0 = self.lag.unwrap_or(target);
        let tc = self.params.lag;
        let lagged = self.has_lag();
        let (model, data, hr) = (&self.model, &mut *self.data, &self.rotor_momentum);
        // the first stage is at self.x: its kinematics may be in `data` already (the outputs')
        let mut current = self.kinematics_at.take().is_some_and(|k| k.same_bits(&self.x));
        let mut x = self.x;
        for i in 0..n {
            let t0 = i as f64 * dt;
            // a stage that overflowed is named as such (ABA would fail on it as on a singular
            // mass matrix, which is not the cause)
            let overflow = || format!("the state became non-finite within the substep from t + {t0} s: the accelerations overflowed");
            x = rk4_step_timed(&x, dt, |tau, s| {
                if !s.is_finite() {
                    return Err(overflow());
                }
                let fresh = std::mem::take(&mut current);
                let singular = |_| {
                    "the mass matrix is not positive definite at this state (the robot's inertia: robotDescription, armature)".to_string()
                };
                if !lagged {
                    return Self::accel(model, data, hr, s, &a, fresh).map_err(singular);
                }
                let mut ai = a;
                ai.thrust = lag_value(y0[0], target[0], tc[0], t0 + tau);
                for k in 0..3 {
                    ai.torque[k] = lag_value(y0[1 + k], target[1 + k], tc[1 + k], t0 + tau);
                }
                Self::accel(model, data, hr, s, &ai, fresh).map_err(singular)
            })?;
            if !x.is_finite() {
                return Err(overflow());
            }
        }
        self.x = x;
        self.lag = Some(std::array::from_fn(|k| lag_value(y0[k], target[k], tc[k], h)));
        Ok(clamped)
    }

    /// Derived outputs of the current state.
    pub fn outputs(&mut self) -> Outputs {
        let (model, data) = (&self.model, &mut *self.data);
        dynamics::kinematics::forward_kinematics_no_derivatives(model, data, &self.x);
        self.kinematics_at = Some(self.x);
        center_of_mass_position_velocity(model, data);
        let fr = &model.frames[model.ee];
        let (rk, pk) = dynamics::kinematics::body_placement(data, fr.body);
        Outputs {
            com: data.com,
            com_velocity: data.com_velocity,
            ee_position: pk + rk * fr.p,
            ee_r: rk * fr.r,
            energy: energy(model, data),
        }
    }

    /// Linear momentum and angular momentum about the CoM, world frame (rotor spin excluded).
    pub fn momenta(&mut self) -> (Vec3, Vec3) {
        let (model, data) = (&self.model, &mut *self.data);
        dynamics::kinematics::forward_kinematics_no_derivatives(model, data, &self.x);
        self.kinematics_at = Some(self.x);
        center_of_mass_position_velocity(model, data);
        let mut hm = data.y_base * data.ov_base;
        for jx in 0..7 {
            hm += data.y[jx] * data.ov[jx];
        }
        let (hl, ha) = (dynamics::spatial::lin(&hm), dynamics::spatial::ang(&hm));
        (hl, ha - data.com.cross(&hl))
    }

    /// Indices of the joints outside their URDF limits.
    pub fn joint_limit_violations(&self) -> [bool; 7] {
        let mut out = [false; 7];
        for (k, b) in self.model.bodies.iter().enumerate() {
            out[k] = self.x.q[k] < b.lower || self.x.q[k] > b.upper;
        }
        out
    }
}
