//! The plant's variable table (`docs/spec/interface.md`) and its value references: the
//! single source of the FMU's dispatch and of its modelDescription.xml.

use dynamics::scenario;
use fmi_export::model_description::{Table, Var, Vr};
use fmu_common::{add_limits, add_robot, LimitVrs, RobotVrs};

/// First value reference of every (vector) variable.
#[derive(Debug, Clone)]
pub struct Vrs {
    // inputs
    pub thrust: Vr,
    pub torque: Vr,
    pub tau: Vr,
    pub base_force: Vr,
    pub base_moment: Vr,
    pub ee_force: Vr,
    pub ee_moment: Vr,
    // parameters
    pub base0_position: Vr,
    pub base0_r: Vr,
    pub base0_velocity: Vr,
    pub base0_omega: Vr,
    pub q0: Vr,
    pub qd0: Vr,
    pub robot: RobotVrs,
    pub limits: LimitVrs,
    pub gyroscope: Vr,
    pub rotor_inertia: [Vr; 2],
    pub rotor_speed: [Vr; 2],
    pub rotor_axis: [Vr; 2],
    pub max_step: Vr,
    pub substeps: Vr,
    pub joint_limit_warning: Vr,
    // outputs
    pub base_position: Vr,
    pub base_r: Vr,
    pub base_velocity: Vr,
    pub base_omega: Vr,
    pub q: Vr,
    pub qd: Vr,
    pub com_position: Vr,
    pub com_velocity: Vr,
    pub ee_position: Vr,
    pub ee_r: Vr,
    pub energy: Vr,
    pub applied_thrust: Vr,
    pub applied_torque: Vr,
    pub applied_tau: Vr,
    pub clamp_thrust: Vr,
    pub clamp_torque: Vr,
    pub clamp_tau: Vr,
    pub joint_limit: Vr,
}

const I3: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

pub fn table() -> (Table, Vrs) {
    let mut t = Table::new();
    let inp = |n: &str, u: &str, d: &str| Var::real(n).input().unit(u).start(0.0).describe(d);
    let thrust = t.add(inp("thrust", "N", "Thrust along body z (clamped to [limits.thrustMin, limits.thrustMax])"));
    let torque = t.add_vector(inp("torque", "N.m", "Body torque on the helicopter, body frame (clamped to ±limits.torque)"), &[0.0; 3]);
    let tau = t.add_vector(inp("tau", "N.m", "Joint torques (clamped to ±limits.tau)"), &[0.0; 7]);
    let base_force = t.add_vector(inp("base.force", "N", "External force at the base origin, world frame"), &[0.0; 3]);
    let base_moment = t.add_vector(inp("base.moment", "N.m", "External moment on the base, world frame"), &[0.0; 3]);
    let ee_force = t.add_vector(inp("ee.force", "N", "External force at the end-effector point, world frame"), &[0.0; 3]);
    let ee_moment = t.add_vector(inp("ee.moment", "N.m", "External moment on the end-effector, world frame"), &[0.0; 3]);

    let par = |n: &str, u: &str, d: &str| Var::real(n).parameter().unit(u).describe(d);
    let base0_position = t.add_vector(par("base0.position", "m", "Initial base origin, world frame"), &scenario::HOVER_BASE_POSITION);
    let base0_r = t.add_matrix(par("base0.R", "1", "Initial base rotation body -> world (must be a rotation)"), &I3);
    let base0_velocity = t.add_vector(par("base0.velocity", "m/s", "Initial base linear velocity, body frame"), &[0.0; 3]);
    let base0_omega = t.add_vector(par("base0.omega", "rad/s", "Initial base angular velocity, body frame"), &[0.0; 3]);
    let q0 = t.add_vector(par("q0", "rad", "Initial joint angles"), &scenario::hover_q());
    let qd0 = t.add_vector(par("qd0", "rad/s", "Initial joint rates"), &[0.0; 7]);
    let robot = add_robot(&mut t);
    let limits = add_limits(&mut t);
    let gyroscope = t.add(
        Var::boolean("gyroscope.enabled")
            .parameter()
            .start_bool(false)
            .describe("Apply the rotors' gyroscopic torque -omega_b x sum(h_i) to the base"),
    );
    let mut rotor_inertia = [0; 2];
    let mut rotor_speed = [0; 2];
    let mut rotor_axis = [0; 2];
    for k in 0..2 {
        let n = format!("rotor{}", k + 1);
        rotor_inertia[k] = t.add(par(&format!("{n}.inertia"), "kg.m2", "Rotor spin inertia").min(0.0).start(scenario::ROTOR_INERTIA));
        let sign = if k == 0 { 1.0 } else { -1.0 };
        rotor_speed[k] = t.add(par(&format!("{n}.speed"), "rad/s", "Rotor spin speed about its axis").start(sign * scenario::ROTOR_SPEED));
        rotor_axis[k] = t.add_vector(par(&format!("{n}.axis"), "1", "Rotor spin axis, body frame (normalised)"), &scenario::rotor_axis(k));
    }
    let max_step = t.add(par("integrator.maxStep", "s", "Largest RK4 substep (a step is split into equal substeps)").min(1e-9).start(1e-3));
    let substeps = t.add(
        Var::integer("integrator.substeps")
            .parameter()
            .min(1.0)
            .max(1e6)
            .start_int(1)
            .describe("Minimum RK4 substeps per communication step"),
    );
    let joint_limit_warning = t.add(Var::boolean("jointLimit.stepWarning").parameter().start_bool(false).describe(
        "fmi2DoStep returns fmi2Warning when a joint leaves its URDF limits (masters that stop on any non-OK status then stop); \
             off: the episode is logged with status fmi2Warning and flagged in jointLimit[k], and the step returns fmi2OK",
    ));

    let out = |n: &str, u: &str, d: &str| Var::real(n).output().unit(u).describe(d);
    let base_position = t.add_vector(out("base.position", "m", "Base origin, world frame"), &[0.0; 3]);
    let base_r = t.add_matrix(out("base.R", "1", "Base rotation body -> world"), &I3);
    let base_velocity = t.add_vector(out("base.velocity", "m/s", "Base origin velocity, body frame"), &[0.0; 3]);
    let base_omega = t.add_vector(out("base.omega", "rad/s", "Base angular velocity, body frame"), &[0.0; 3]);
    let q = t.add_vector(out("q", "rad", "Joint angles"), &[0.0; 7]);
    let qd = t.add_vector(out("qd", "rad/s", "Joint rates"), &[0.0; 7]);
    let com_position = t.add_vector(out("com.position", "m", "System centre of mass, world frame"), &[0.0; 3]);
    let com_velocity = t.add_vector(out("com.velocity", "m/s", "System centre-of-mass velocity, world frame"), &[0.0; 3]);
    let ee_position = t.add_vector(out("ee.position", "m", "End-effector position, world frame"), &[0.0; 3]);
    let ee_r = t.add_matrix(out("ee.R", "1", "End-effector rotation ee -> world"), &I3);
    let energy = t.add(out("energy", "J", "Kinetic + potential energy (rotor spin excluded)"));
    let actuators: Vec<Vr> = std::iter::once(thrust).chain(torque..torque + 3).chain(tau..tau + 7).collect();
    let applied_thrust = t.add(out("applied.thrust", "N", "Thrust after clamping").depends_on(&[thrust]));
    let applied_torque =
        t.add_vector_with(out("applied.torque", "N.m", "Body torque after clamping"), 3, |k, v| v.depends_on(&[torque + k as Vr]));
    let applied_tau =
        t.add_vector_with(out("applied.tau", "N.m", "Joint torques after clamping"), 7, |k, v| v.depends_on(&[tau + k as Vr]));
    let flag = |n: &str, d: &str| Var::boolean(n).output().describe(d);
    let clamp_thrust = t.add(flag("clamp.thrust", "The thrust input is being clamped").depends_on(&[thrust]));
    let clamp_torque = t.add(flag("clamp.torque", "A body torque input is being clamped").depends_on(&actuators[1..4]));
    let clamp_tau = t.add(flag("clamp.tau", "A joint torque input is being clamped").depends_on(&actuators[4..]));
    let joint_limit = t.add_vector_with(flag("jointLimit", "Joint outside its URDF limits (reported, not enforced)"), 7, |_, v| v);
    let vrs = Vrs {
        thrust,
        torque,
        tau,
        base_force,
        base_moment,
        ee_force,
        ee_moment,
        base0_position,
        base0_r,
        base0_velocity,
        base0_omega,
        q0,
        qd0,
        robot,
        limits,
        gyroscope,
        rotor_inertia,
        rotor_speed,
        rotor_axis,
        max_step,
        substeps,
        joint_limit_warning,
        base_position,
        base_r,
        base_velocity,
        base_omega,
        q,
        qd,
        com_position,
        com_velocity,
        ee_position,
        ee_r,
        energy,
        applied_thrust,
        applied_torque,
        applied_tau,
        clamp_thrust,
        clamp_torque,
        clamp_tau,
        joint_limit,
    };
    (t, vrs)
}
