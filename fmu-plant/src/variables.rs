//! The plant's variables (`docs/spec/interface.md`), each declared once: the value
//! references and the table (the single source of the FMU's dispatch and of its
//! modelDescription.xml) come from this list.

use dynamics::scenario;
use fmi_export::model_description::{variables, Var, Vr};
use fmu_common::{add_limits, add_robot, CommandVrs, LimitVrs, RobotVrs, Side, StateVrs, TIME_CONSTANT_MAX};

/// Rotor spin inertia bound, kg m² (scenario.md: 0.25 kg m²).
pub const ROTOR_INERTIA_MAX: f64 = 100.0;
/// Rotor spin speed bound, rad/s (scenario.md: 100 rad/s; ~95,000 rpm).
pub const ROTOR_SPEED_MAX: f64 = 1e4;

const I3: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

variables! {
    /// First value reference of every (vector) variable.
    pub struct Vrs in t {
        // inputs
        /// `thrust`, `torque[k]`, `tau[k]`: the controller's commands (same names).
        pub commands: CommandVrs = CommandVrs::add(&mut t, Side::Input, |v| v);
        let inp = |n: &str, u: &str, d: &str| Var::real(n).input().unit(u).start(0.0).describe(d);
        pub base_force: Vr = t.add_vector(inp("base.force", "N", "External force at the base origin, world frame"), &[0.0; 3]);
        pub base_moment: Vr = t.add_vector(inp("base.moment", "N.m", "External moment on the base, world frame"), &[0.0; 3]);
        pub ee_force: Vr = t.add_vector(inp("ee.force", "N", "External force at the end-effector point, world frame"), &[0.0; 3]);
        pub ee_moment: Vr = t.add_vector(inp("ee.moment", "N.m", "External moment on the end-effector, world frame"), &[0.0; 3]);
        pub payload_mass: Vr = t.add(
            inp("payload.mass", "kg", "Mass of a payload held rigidly at the end-effector (a point mass; 0: none), taken at each step")
                .min(0.0)
                .max(crate::plant::PAYLOAD_MASS_MAX),
        );
        pub payload_com: Vr = t.add_vector(
            inp("payload.com", "m", "The payload's position in the end-effector frame (at most 0.5 m from the end-effector point)")
                .min(-crate::plant::PAYLOAD_OFFSET_MAX)
                .max(crate::plant::PAYLOAD_OFFSET_MAX),
            &[0.0; 3],
        );
        // parameters
        let par = |n: &str, u: &str, d: &str| Var::real(n).parameter().unit(u).describe(d);
        // initial states within bounds that keep every derived output finite
        pub base0_position: Vr = t.add_vector(
            par("base0.position", "m", "Initial base origin, world frame").min(-1e6).max(1e6),
            &scenario::HOVER_BASE_POSITION,
        );
        let entry = 1.0 + fmu_common::ROTATION_TOLERANCE;
        pub base0_r: Vr = t.add_matrix(par("base0.R", "1", "Initial base rotation body -> world (must be a rotation)").min(-entry).max(entry), &I3);
        pub base0_velocity: Vr = t.add_vector(par("base0.velocity", "m/s", "Initial base linear velocity, body frame").min(-1e3).max(1e3), &[0.0; 3]);
        pub base0_omega: Vr = t.add_vector(par("base0.omega", "rad/s", "Initial base angular velocity, body frame").min(-1e3).max(1e3), &[0.0; 3]);
        pub q0: Vr = t.add_vector(par("q0", "rad", "Initial joint angles").min(-1e3).max(1e3), &scenario::hover_q());
        pub qd0: Vr = t.add_vector(par("qd0", "rad/s", "Initial joint rates").min(-1e3).max(1e3), &[0.0; 7]);
        pub robot: RobotVrs = add_robot(&mut t);
        pub limits: LimitVrs = add_limits(&mut t);
        pub gyroscope: Vr = t.add(
            Var::boolean("gyroscope.enabled")
                .parameter()
                .start_bool(false)
                .describe("Apply the rotors' gyroscopic torque -omega_b x sum(h_i) to the base"),
        );
        // rotor k: inertia, speed, axis
        let rotors: [(Vr, Vr, Vr); 2] = [0, 1].map(|k| {
            let n = format!("rotor{}", k + 1);
            let sign = if k == 0 { 1.0 } else { -1.0 };
            (
                t.add(par(&format!("{n}.inertia"), "kg.m2", "Rotor spin inertia").min(0.0).max(ROTOR_INERTIA_MAX).start(scenario::ROTOR_INERTIA)),
                t.add(
                    par(&format!("{n}.speed"), "rad/s", "Rotor spin speed about its axis")
                        .min(-ROTOR_SPEED_MAX)
                        .max(ROTOR_SPEED_MAX)
                        .start(sign * scenario::ROTOR_SPEED),
                ),
                t.add_vector(
                    par(&format!("{n}.axis"), "1", "Rotor spin axis, body frame (normalised; a direction's components, in [-1, 1])").min(-1.0).max(1.0),
                    &scenario::rotor_axis(k),
                ),
            )
        });
        pub rotor_inertia: [Vr; 2] = rotors.map(|r| r.0);
        pub rotor_speed: [Vr; 2] = rotors.map(|r| r.1);
        pub rotor_axis: [Vr; 2] = rotors.map(|r| r.2);
        pub max_step: Vr =
            t.add(par("integrator.maxStep", "s", "Largest RK4 substep (a step is split into equal substeps)").min(1e-9).max(TIME_CONSTANT_MAX).start(1e-3));
        pub substeps: Vr = t.add(
            Var::integer("integrator.substeps")
                .parameter()
                .min(1.0)
                .max(dynamics::rk4::MAX_SUBSTEPS)
                .start_int(1)
                .describe("Minimum RK4 substeps per communication step (at most the per-step bound)"),
        );
        let lag = |n: &str, d: &str| {
            par(n, "s", &format!("Time constant T of the first-order actuator lag T dy/dt = u - y on {d} (0: no lag); the lag starts at the clamped input of the first step"))
                .min(0.0)
                .max(1e6)
                .start(0.0)
        };
        pub lag_thrust: Vr = t.add(lag("lag.thrust", "the thrust"));
        pub lag_torque: Vr = t.add_vector(lag("lag.torque", "the body torque about this body axis"), &[0.0; 3]);
        pub joint_limit_warning: Vr = t.add(
            Var::boolean("jointLimit.stepWarning").parameter().start_bool(false).describe(
                "fmi2DoStep returns fmi2Warning when a joint leaves its URDF limits (masters that stop on any non-OK status then stop); \
                 off: the episode is logged with status fmi2Warning and flagged in jointLimit[k], and the step returns fmi2OK",
            ),
        );
        // outputs
        /// `base.position[k]`, `base.R[i,j]`, `base.velocity[k]`, `base.omega[k]`, `q[k]`, `qd[k]`.
        pub state: StateVrs = StateVrs::add(&mut t, Side::Output);
        let out = |n: &str, u: &str, d: &str| Var::real(n).output().unit(u).describe(d);
        pub com_position: Vr = t.add_vector(out("com.position", "m", "System centre of mass, world frame"), &[0.0; 3]);
        pub com_velocity: Vr = t.add_vector(out("com.velocity", "m/s", "System centre-of-mass velocity, world frame"), &[0.0; 3]);
        pub ee_position: Vr = t.add_vector(out("ee.position", "m", "End-effector position, world frame"), &[0.0; 3]);
        pub ee_r: Vr = t.add_matrix(out("ee.R", "1", "End-effector rotation ee -> world"), &I3);
        pub energy: Vr = t.add(out("energy", "J", "Kinetic + potential energy (rotor spin excluded)"));
        let c = commands.clone();
        pub applied_thrust: Vr = t.add(out("applied.thrust", "N", "Thrust acting on the base: clamped, then lagged (lag.thrust)").depends_on(&[c.thrust]));
        pub applied_torque: Vr = t.add_vector_with(out("applied.torque", "N.m", "Body torque acting on the base: clamped, then lagged (lag.torque)"), 3, |k, v| {
            v.depends_on(&[c.torque + k as Vr])
        });
        pub applied_tau: Vr =
            t.add_vector_with(out("applied.tau", "N.m", "Joint torques after clamping"), 7, |k, v| v.depends_on(&[c.tau + k as Vr]));
        let actuators = c.all();
        let flag = |n: &str, d: &str| Var::boolean(n).output().describe(d);
        pub clamp_thrust: Vr = t.add(flag("clamp.thrust", "The thrust input is being clamped").depends_on(&[c.thrust]));
        pub clamp_torque: Vr = t.add(flag("clamp.torque", "A body torque input is being clamped").depends_on(&actuators[1..4]));
        pub clamp_tau: Vr = t.add(flag("clamp.tau", "A joint torque input is being clamped").depends_on(&actuators[4..]));
        pub joint_limit: Vr = t.add_vector_with(flag("jointLimit", "Joint outside its URDF limits (reported, not enforced)"), 7, |_, v| v);
    }
}
