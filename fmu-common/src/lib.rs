//! Variables and helpers both FMUs share, so their tables and checks cannot drift apart:
//! the robot description (`robotDescription`, `armature[k]`, `g`), the Table I actuator
//! limits (`limits.*`), and reading 3-vectors and row-major 3×3 matrices from the values.

use dynamics::scenario::{self, Limits};
use dynamics::spatial::{Mat3, Vec3};
use dynamics::AerialManipulator;
use fmi_export::model_description::{Description, ModelInfo, Table, Var, Vr};
use fmi_export::Values;
use nalgebra::SVector;

/// `Description` and the value references of a table, built once.
pub fn describe<V>(info: ModelInfo, (table, vrs): (Table, V)) -> (Description, V) {
    (Description::new(info, table).expect("the variable table is valid"), vrs)
}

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

/// `robotDescription`, `armature[1..7]`, `g`.
#[derive(Clone, Debug)]
pub struct RobotVrs {
    pub robot_description: Vr,
    pub armature: Vr,
    pub gravity: Vr,
}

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
            .describe("Reflected rotor inertia added to each joint's diagonal of M (the same in plant and controller)"),
        &[dynamics::DEFAULT_ARMATURE; 7],
    );
    let gravity = t.add(
        Var::real("g")
            .parameter()
            .unit("m/s2")
            .min(0.0)
            .start(dynamics::model::STANDARD_GRAVITY)
            .describe("Gravitational acceleration (along -world z)"),
    );
    RobotVrs { robot_description, armature, gravity }
}

/// The robot of these parameters; the message names `robotDescription` on failure.
pub fn load_robot(v: &Values, r: &RobotVrs, resources: Option<&std::path::Path>) -> Result<(AerialManipulator, String), String> {
    let armature = SVector::<f64, 7>::from_column_slice(v.reals(r.armature, 7));
    let (mut model, source) = AerialManipulator::from_description(&v.string[r.robot_description as usize], resources, &armature)
        .map_err(|e| format!("robotDescription: {e}"))?;
    model.gravity = v.real[r.gravity as usize];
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
    let par = |n: &str, u: &str, d: &str| Var::real(n).parameter().unit(u).min(0.0).describe(d);
    LimitVrs {
        thrust_min: t.add(par("limits.thrustMin", "N", "Minimum thrust (Table I)").start(scenario::THRUST_MIN)),
        thrust_max: t.add(par("limits.thrustMax", "N", "Maximum thrust (Table I)").start(scenario::THRUST_MAX)),
        torque: t.add_vector(par("limits.torque", "N.m", "Maximum |body torque| per axis (Table I)"), &[scenario::TORQUE_MAX; 3]),
        tau: t.add_vector(par("limits.tau", "N.m", "Maximum |joint torque| (Table I)"), &scenario::TAU_MAX),
    }
}

pub fn read_limits(v: &Values, r: &LimitVrs) -> Result<Limits, String> {
    let l = Limits {
        thrust_min: v.real[r.thrust_min as usize],
        thrust_max: v.real[r.thrust_max as usize],
        torque: v3(v, r.torque),
        tau: SVector::from_column_slice(v.reals(r.tau, 7)),
    };
    if l.thrust_min > l.thrust_max {
        return Err(format!("parameter limits.thrustMin ({}) exceeds limits.thrustMax ({})", l.thrust_min, l.thrust_max));
    }
    Ok(l)
}
