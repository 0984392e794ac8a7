//! The plant's simulation, without FMI: input clamping to the actuator limits, the rotor
//! gyroscope, external wrenches, fixed-step RK4 on SE(3) × R⁷ over a held input, and the
//! derived outputs.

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
}

impl Default for PlantParams {
    fn default() -> Self {
        PlantParams { limits: Limits::default(), rotors: Vec::new(), max_step: 1e-3, substeps: 1 }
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
}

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
    pub model: AerialManipulator,
    data: Box<AerialManipulatorData>,
    pub params: PlantParams,
    pub x: AerialManipulatorState,
    /// Net rotor angular momentum in the body frame.
    rotor_momentum: Vec3,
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
        Plant { model, data, params, x: x0, rotor_momentum }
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
    ) -> Result<V13, SingularMassMatrix> {
        dynamics::kinematics::forward_kinematics_no_derivatives(model, data, x);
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
    pub fn step(&mut self, u: &Inputs, h: f64) -> Result<Clamped, String> {
        let (a, clamped) = self.clamp(u);
        let n = self.substeps(h) as usize;
        let dt = h / n as f64;
        let (model, data, hr) = (&self.model, &mut *self.data, &self.rotor_momentum);
        let mut x = self.x;
        for _ in 0..n {
            x = rk4_step(&x, dt, |s| Self::accel(model, data, hr, s, &a))
                .map_err(|_| "the mass matrix is not positive definite".to_string())?;
            if !x.is_finite() {
                return Err("the state became non-finite".into());
            }
        }
        self.x = x;
        Ok(clamped)
    }

    /// Derived outputs of the current state.
    pub fn outputs(&mut self) -> Outputs {
        let (model, data) = (&self.model, &mut *self.data);
        forward_kinematics(model, data, &self.x);
        center_of_mass(model, data);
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
        forward_kinematics(model, data, &self.x);
        center_of_mass(model, data);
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
