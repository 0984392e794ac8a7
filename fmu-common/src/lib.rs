//! Variables and helpers both FMUs share, so their tables and checks cannot drift apart:
//! the robot description (`robotDescription`, `armature[k]`, `g`), the Table I actuator
//! limits (`limits.*`), and reading 3-vectors and row-major 3×3 matrices from the values;
//! [`persist`]: a model's part of an FMU state, declared once; [`reference`]: the reference
//! block a trajectory source outputs and the controller receives.

pub mod persist;
pub mod reference;

use dynamics::scenario::{self, Limits};
use dynamics::spatial::{Mat3, Vec3};
use dynamics::{AerialManipulator, AerialManipulatorState};
use fmi_export::model_description::{Table, Var, Vr};
use fmi_export::Values;
use nalgebra::SVector;

pub fn v3(v: &Values, vr: Vr) -> Vec3 {
    Vec3::from(v.array::<3>(vr))
}

pub fn put3(v: &mut Values, vr: Vr, x: &Vec3) {
    v.set_reals(vr, x.as_slice());
}

/// `R[i,j]`, row-major from `vr`.
pub fn m3(v: &Values, vr: Vr) -> Mat3 {
    Mat3::from_row_slice(v.reals(vr, 9))
}

pub fn put_m3(v: &mut Values, vr: Vr, m: &Mat3) {
    v.set_reals(vr, m.transpose().as_slice());
}

/// Upper bound of `g`, m/s² (about ten times the Earth's).
pub const GRAVITY_MAX: f64 = 100.0;

/// `robotDescription`, `armature[1..7]`, `g`.
#[derive(Clone, Debug)]
pub struct RobotVrs {
    pub robot_description: Vr,
    pub armature: Vr,
    pub gravity: Vr,
}

/// Upper bounds of the parameters' physical ranges shared by the plant and the controller
/// (generous: a helicopter of a few hundred kilograms, rotors and arms far past the LWR's):
/// joint armature, kg m²;
pub const ARMATURE_MAX: f64 = 100.0;
/// thrust limits, N (Table I: 0 .. 1200 N);
pub const THRUST_BOUND: f64 = 1e5;
/// body and joint torque limits, N m (Table I: 50 .. 200 N m).
pub const TORQUE_BOUND: f64 = 1e4;
/// A payload held at the end-effector (the plant's inputs, a source's events): mass bound,
/// kg, and its largest distance from the end-effector point, m.
pub const PAYLOAD_MASS_MAX: f64 = 10.0;
pub const PAYLOAD_OFFSET_MAX: f64 = 0.5;
/// Longest time constant or step a parameter may give, s.
pub const TIME_CONSTANT_MAX: f64 = 100.0;
/// Bound on a point in time a parameter gives (a waypoint, a wrench window's edges), s:
/// 11.6 days of simulated time.
pub const TIME_BOUND: f64 = 1e6;

pub fn add_robot(t: &mut Table) -> RobotVrs {
    let robot_description = t.add(
        Var::string("robotDescription")
            .parameter()
            .start_str("")
            .describe("URDF path; empty = resources/aerial_manipulator.urdf bundled in the FMU"),
    );
    let armature = t.add_vector(
        Var::real("armature")
            .parameter()
            .unit("kg.m2")
            .min(0.0)
            .max(ARMATURE_MAX)
            .describe("Reflected rotor inertia added to each joint's diagonal of M (the same in plant and controller)"),
        &[dynamics::DEFAULT_ARMATURE; 7],
    );
    let gravity = t.add(
        Var::real("g")
            .parameter()
            .unit("m/s2")
            .min(0.0)
            .max(GRAVITY_MAX)
            .start(dynamics::model::STANDARD_GRAVITY)
            .describe("Gravitational acceleration (along -world z)"),
    );
    RobotVrs { robot_description, armature, gravity }
}

/// The URDF every FMU ships in its `resources/` folder (a copy of the compiled-in
/// [`dynamics::BUNDLED_URDF`]).
pub const BUNDLED_URDF_FILE: &str = "aerial_manipulator.urdf";

/// The robot of these parameters, and where it came from (for the log); the message names
/// `robotDescription` on failure.
///
/// `robotDescription` empty means the URDF bundled in the FMU: `resources/aerial_manipulator.urdf`
/// of the folder the importer gave (`fmuResourceLocation`, [`fmi_export::Context::resources`]).
/// When a location was given, that file must be readable: a missing or unreadable file is an
/// error naming its path, never a fallback. Only when no location was given (NULL or empty:
/// in-process use, some importers) is the identical compiled-in copy used, and the returned
/// source says so. A non-empty `robotDescription` is the path of a URDF file.
pub fn load_robot(v: &Values, r: &RobotVrs, resources: Option<&std::path::Path>) -> Result<(AerialManipulator, String), String> {
    let armature = SVector::<f64, 7>::from_column_slice(v.reals(r.armature, 7));
    let description = &v.string[r.robot_description];
    let (mut model, source) = if !description.is_empty() {
        AerialManipulator::from_description(description, None, &armature).map_err(|e| format!("robotDescription: {e}"))?
    } else if let Some(dir) = resources {
        let path = dir.join(BUNDLED_URDF_FILE);
        let text = std::fs::read_to_string(&path).map_err(|e| {
            format!(
                "robotDescription is empty (the URDF bundled in the FMU), but {} cannot be read: {e} (fmuResourceLocation names {}: the unpacked FMU's resources folder is expected there)",
                path.display(),
                dir.display()
            )
        })?;
        let model = AerialManipulator::from_urdf_str(&text, dynamics::EE_FRAME, &armature)
            .map_err(|e| format!("robotDescription: the bundled URDF {}: {e}", path.display()))?;
        (model, path.display().to_string())
    } else {
        let model = AerialManipulator::from_urdf_str(dynamics::BUNDLED_URDF, dynamics::EE_FRAME, &armature)
            .map_err(|e| format!("robotDescription: the compiled-in URDF: {e}"))?;
        (model, format!("the compiled-in copy of {BUNDLED_URDF_FILE} (no fmuResourceLocation was given)"))
    };
    model.gravity = v.real[r.gravity];
    Ok((model, source))
}

/// `limits.thrustMin`, `limits.thrustMax`, `limits.torque[1..3]`, `limits.tau[1..7]`.
#[derive(Clone, Debug)]
pub struct LimitVrs {
    pub thrust_min: Vr,
    pub thrust_max: Vr,
    pub torque: Vr,
    pub tau: Vr,
}

pub fn add_limits(t: &mut Table) -> LimitVrs {
    let par = |n: &str, u: &str, d: &str, max: f64| Var::real(n).parameter().unit(u).min(0.0).max(max).describe(d);
    LimitVrs {
        thrust_min: t.add(par("limits.thrustMin", "N", "Minimum thrust (Table I)", THRUST_BOUND).start(scenario::THRUST_MIN)),
        thrust_max: t.add(par("limits.thrustMax", "N", "Maximum thrust (Table I)", THRUST_BOUND).start(scenario::THRUST_MAX)),
        torque: t
            .add_vector(par("limits.torque", "N.m", "Maximum |body torque| per axis (Table I)", TORQUE_BOUND), &[scenario::TORQUE_MAX; 3]),
        tau: t.add_vector(par("limits.tau", "N.m", "Maximum |joint torque| (Table I)", TORQUE_BOUND), &scenario::TAU_MAX),
    }
}

pub fn read_limits(v: &Values, r: &LimitVrs) -> Result<Limits, String> {
    let l = Limits {
        thrust_min: v.real[r.thrust_min],
        thrust_max: v.real[r.thrust_max],
        torque: v3(v, r.torque),
        tau: SVector::from_column_slice(v.reals(r.tau, 7)),
    };
    if l.thrust_min > l.thrust_max {
        return Err(format!("parameter limits.thrustMin ({}) exceeds limits.thrustMax ({})", l.thrust_min, l.thrust_max));
    }
    Ok(l)
}

/// Largest `max|RᵀR − I|` (and `|det R − 1|`) for a matrix to count as a rotation, wherever a
/// rotation is given (parameters, inputs): loose enough for a rotation that went through
/// another tool's arithmetic or a text file, tight enough that orthonormalising changes it
/// only by that much.
pub const ROTATION_TOLERANCE: f64 = 1e-6;

/// `Ok` when `r` is a rotation to [`ROTATION_TOLERANCE`]; else a message naming `what`
/// (e.g. "input base.R").
pub fn check_rotation(what: &str, r: &Mat3) -> Result<(), String> {
    let orth = (r.transpose() * r - Mat3::identity()).amax();
    let det = r.determinant();
    if orth <= ROTATION_TOLERANCE && (det - 1.0).abs() <= ROTATION_TOLERANCE {
        Ok(())
    } else {
        Err(format!(
            "{what} is not a rotation matrix: max|R^T R - I| = {orth:.3e}, det(R) = {det:.6} (needs <= {ROTATION_TOLERANCE:e} and 1 ± {ROTATION_TOLERANCE:e})"
        ))
    }
}

/// Which side of the connection a shared block is declared for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// The FMU computes it (plant: state; controller: commands).
    Output,
    /// The FMU receives it (controller: state; plant: commands).
    Input,
}

/// The state the plant outputs and the controller receives, under the same names:
/// `base.position[k]`, `base.R[i,j]`, `base.velocity[k]`, `base.omega[k]` (body frame),
/// `q[k]`, `qd[k]`. Start values: the hover state of the scenario.
#[derive(Clone, Debug)]
pub struct StateVrs {
    pub base_position: Vr,
    pub base_r: Vr,
    pub base_velocity: Vr,
    pub base_omega: Vr,
    pub q: Vr,
    pub qd: Vr,
}

const I3: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

impl StateVrs {
    pub fn add(t: &mut Table, side: Side) -> StateVrs {
        let var = |n: &str, u: &str, d: &str| {
            let v = Var::real(n).unit(u).describe(d);
            match side {
                Side::Output => v.output(),
                Side::Input => v.input(),
            }
        };
        StateVrs {
            base_position: t.add_vector(var("base.position", "m", "Helicopter (base) origin, world frame"), &scenario::HOVER_BASE_POSITION),
            base_r: t.add_matrix(var("base.R", "1", "Base rotation body -> world"), &I3),
            base_velocity: t.add_vector(var("base.velocity", "m/s", "Base origin velocity, body frame"), &[0.0; 3]),
            base_omega: t.add_vector(var("base.omega", "rad/s", "Base angular velocity, body frame"), &[0.0; 3]),
            q: t.add_vector(var("q", "rad", "Joint angles"), &scenario::hover_q()),
            qd: t.add_vector(var("qd", "rad/s", "Joint rates"), &[0.0; 7]),
        }
    }

    /// `(first value reference, count)` of each variable, in declaration order.
    pub fn blocks(&self) -> [(Vr, u32); 6] {
        [(self.base_position, 3), (self.base_r, 9), (self.base_velocity, 3), (self.base_omega, 3), (self.q, 7), (self.qd, 7)]
    }

    /// The 32 value references in declaration order.
    pub fn all(&self) -> Vec<Vr> {
        self.blocks().iter().flat_map(|&(vr, n)| vr..vr + n).collect()
    }

    /// The state in the values; `base.R` must be a rotation ([`check_rotation`]).
    pub fn read(&self, v: &Values) -> Result<AerialManipulatorState, String> {
        let r = m3(v, self.base_r);
        check_rotation("input base.R", &r)?;
        let mut vel = SVector::<f64, 13>::zeros();
        vel.fixed_rows_mut::<3>(0).copy_from(&v3(v, self.base_velocity));
        vel.fixed_rows_mut::<3>(3).copy_from(&v3(v, self.base_omega));
        vel.fixed_rows_mut::<7>(6).copy_from_slice(v.reals(self.qd, 7));
        Ok(AerialManipulatorState { p: v3(v, self.base_position), r, q: SVector::from_column_slice(v.reals(self.q, 7)), v: vel })
    }

    pub fn write(&self, v: &mut Values, x: &AerialManipulatorState) {
        put3(v, self.base_position, &x.p);
        put_m3(v, self.base_r, &x.r);
        put3(v, self.base_velocity, &x.v_b());
        put3(v, self.base_omega, &x.omega_b());
        v.reals_mut(self.q, 7).copy_from_slice(x.q.as_slice());
        v.reals_mut(self.qd, 7).copy_from_slice(x.v.fixed_rows::<7>(6).as_slice());
    }
}

/// The actuator commands the controller outputs and the plant receives: `thrust` (body z),
/// `torque[k]` (body frame), `tau[k]`.
#[derive(Clone, Debug)]
pub struct CommandVrs {
    pub thrust: Vr,
    pub torque: Vr,
    pub tau: Vr,
}

/// Thrust, body torques and joint torques.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Commands {
    pub thrust: f64,
    pub torque: Vec3,
    pub tau: SVector<f64, 7>,
}

impl Commands {
    /// As the generalized force they command, `[0, 0, f; μ; τ]` (body-frame base wrench).
    pub fn generalized(&self) -> SVector<f64, 13> {
        let mut u = SVector::<f64, 13>::zeros();
        u[2] = self.thrust;
        u.fixed_rows_mut::<3>(3).copy_from(&self.torque);
        u.fixed_rows_mut::<7>(6).copy_from(&self.tau);
        u
    }
}

impl CommandVrs {
    /// The outputs' dependencies (`depends`: the controller's inputs) are declared by the
    /// caller through `out`.
    pub fn add(t: &mut Table, side: Side, out: impl Fn(Var) -> Var) -> CommandVrs {
        let var = |n: &str, d: &str| {
            let v = Var::real(n).unit("N.m").describe(d);
            match side {
                Side::Output => out(v.output()),
                Side::Input => v.input().start(0.0),
            }
        };
        let (thrust_d, torque_d, tau_d) = match side {
            Side::Output => {
                ("Thrust command (saturated)", "Body torque command, body frame (saturated)", "Joint torque commands (saturated)")
            }
            Side::Input => (
                "Thrust along body z (clamped to [limits.thrustMin, limits.thrustMax])",
                "Body torque on the helicopter, body frame (clamped to ±limits.torque)",
                "Joint torques (clamped to ±limits.tau)",
            ),
        };
        CommandVrs {
            thrust: t.add(var("thrust", thrust_d).unit("N")),
            torque: t.add_vector(var("torque", torque_d), &[0.0; 3]),
            tau: t.add_vector(var("tau", tau_d), &[0.0; 7]),
        }
    }

    /// The 11 value references in declaration order.
    pub fn all(&self) -> Vec<Vr> {
        std::iter::once(self.thrust).chain(self.torque..self.torque + 3).chain(self.tau..self.tau + 7).collect()
    }

    pub fn read(&self, v: &Values) -> Commands {
        Commands { thrust: v.real[self.thrust], torque: v3(v, self.torque), tau: SVector::from_column_slice(v.reals(self.tau, 7)) }
    }

    pub fn write(&self, v: &mut Values, c: &Commands) {
        v.real[self.thrust] = c.thrust;
        put3(v, self.torque, &c.torque);
        v.reals_mut(self.tau, 7).copy_from_slice(c.tau.as_slice());
    }
}
