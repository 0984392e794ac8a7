//! The controller's variable table (`docs/spec/interface.md`): inputs named like the
//! plant's outputs, commands named like the plant's inputs, gains of Table II, limits of
//! Table I, the reference's constants, and diagnostics.

use crate::law::ControllerParams;
use crate::reference::ReferenceParams;
use dynamics::scenario;
use fmi_export::model_description::{Table, Var, Vr};
use fmu_common::{add_limits, add_robot, LimitVrs, RobotVrs};

#[derive(Debug, Clone)]
pub struct Vrs {
    // inputs
    pub base_position: Vr,
    pub base_r: Vr,
    pub base_velocity: Vr,
    pub base_omega: Vr,
    pub q: Vr,
    pub qd: Vr,
    // parameters
    pub kx: Vr,
    pub dx: Vr,
    pub k_r: Vr,
    pub k_w: Vr,
    pub lambda_bar: Vr,
    pub ky: Vr,
    pub kz: Vr,
    pub limits: LimitVrs,
    pub saturate: Vr,
    pub ref_center: Vr,
    pub ref_basic_amplitude: Vr,
    pub ref_basic_frequency: Vr,
    pub ref_drift: Vr,
    pub ref_agile_amplitude: Vr,
    pub ref_agile_frequency: Vr,
    pub ref_orientation_amplitude: Vr,
    pub ref_orientation_frequency: Vr,
    pub ref_com_offset: Vr,
    pub ref_yaw_rate: Vr,
    pub cond_max: Vr,
    pub thrust_floor: Vr,
    pub robot: RobotVrs,
    pub robust_lag: Vr,
    pub robust_observer: Vr,
    pub robust_sample_time: Vr,
    pub predict: Vr,
    pub predict_max_step: Vr,
    pub correct_prediction: Vr,
    pub detect_order: Vr,
    pub hold_steps: Vr,
    // outputs
    pub thrust: Vr,
    pub torque: Vr,
    pub tau: Vr,
    pub raw_thrust: Vr,
    pub raw_torque: Vr,
    pub raw_tau: Vr,
    pub err_com: Vr,
    pub err_r: Vr,
    pub err_omega: Vr,
    pub err_y: Vr,
    pub err_z: Vr,
    pub err_ee_position: Vr,
    pub err_ee_angle: Vr,
    pub j3_cond: Vr,
    pub flag_saturated: Vr,
    pub flag_singular: Vr,
    pub flag_zero_thrust: Vr,
    pub flag_heading: Vr,
    pub ref_ee_position: Vr,
    pub ref_ee_r: Vr,
    pub ref_com_position: Vr,
    pub ref_yaw: Vr,
    pub robust_torque_estimate: Vr,
    pub law_time: Vr,
    pub horizon: Vr,
    pub flag_startup_hold: Vr,
    pub order_coefficient: Vr,
    pub flag_predicting: Vr,
}

const I3: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

pub fn table() -> (Table, Vrs) {
    let d = ControllerParams::default();
    let rp = ReferenceParams::default();
    let mut t = Table::new();
    let inp = |n: &str, u: &str, desc: &str| Var::real(n).input().unit(u).describe(desc);
    let base_position = t.add_vector(inp("base.position", "m", "Measured helicopter origin, world frame"), &scenario::HOVER_BASE_POSITION);
    let base_r = t.add_matrix(inp("base.R", "1", "Measured base rotation body -> world"), &I3);
    let base_velocity = t.add_vector(inp("base.velocity", "m/s", "Measured base velocity, body frame"), &[0.0; 3]);
    let base_omega = t.add_vector(inp("base.omega", "rad/s", "Measured base angular velocity, body frame"), &[0.0; 3]);
    let q = t.add_vector(inp("q", "rad", "Measured joint angles"), &scenario::hover_q());
    let qd = t.add_vector(inp("qd", "rad/s", "Measured joint rates"), &[0.0; 7]);
    let inputs: Vec<Vr> = (base_position..qd + 7).collect();

    let par = |n: &str, u: &str, desc: &str| Var::real(n).parameter().unit(u).describe(desc);
    let diag3 = |m: &nalgebra::Matrix3<f64>| [m[(0, 0)], m[(1, 1)], m[(2, 2)]];
    let kx = t.add_vector(par("Kx", "N/m", "CoM stiffness K_x (diagonal), eq (10)").min(0.0), &diag3(&d.com.kx));
    let dx = t.add_vector(par("Dx", "N.s/m", "CoM damping D_x (diagonal), eq (10)").min(0.0), &diag3(&d.com.dx));
    let k_r = t.add(par("kR", "N.m", "Attitude gain k_R, eq (16)").min(0.0).start(d.attitude.k_r));
    let k_w = t.add(par("kOmega", "N.m.s/rad", "Angular-rate gain k_omega, eq (16)").min(0.0).start(d.attitude.k_w));
    let lambda_bar = t.add_vector(
        par("LambdaBar2", "kg.m2", "Desired attitude inertia (diagonal, > 0), eq (16)").min(0.0),
        &diag3(&d.attitude.lambda_bar),
    );
    let ky = t
        .add_vector(par("Ky", "1/s", "Task error gains K_y (diagonal: position, orientation, q3), eq (18)").min(0.0), d.task.ky.as_slice());
    let kz_diag: Vec<f64> = (0..7).map(|k| d.task.kz[(k, k)]).collect();
    let kz = t.add_vector(par("Kz", "N.m.s/rad", "Task velocity gains K_z (diagonal), eq (19)").min(0.0), &kz_diag);
    let limits = add_limits(&mut t);
    let saturate = t.add(Var::boolean("saturate").parameter().start_bool(true).describe("Saturate the commands to the limits"));
    let ref_center = t.add_vector(par("reference.center", "m", "Centre of the basic motion x_c, eq (28)"), rp.center.as_slice());
    let ref_basic_amplitude =
        t.add(par("reference.basicAmplitude", "m", "Amplitude of the basic motion, eq (28)").start(rp.basic_amplitude));
    let ref_basic_frequency =
        t.add(par("reference.basicFrequency", "rad/s", "Angular frequency of the basic motion, eq (28)").start(rp.basic_frequency));
    let ref_drift = t.add(par("reference.drift", "1/s", "Vertical drift inside the basic motion, eq (28)").start(rp.drift));
    let ref_agile_amplitude =
        t.add(par("reference.agileAmplitude", "m", "Amplitude of the agile motion x_a, eq (28)").start(rp.agile_amplitude));
    let ref_agile_frequency =
        t.add(par("reference.agileFrequency", "rad/s", "Angular frequency of the agile motion, eq (28)").start(rp.agile_frequency));
    let ref_orientation_amplitude =
        t.add(par("reference.orientationAmplitude", "rad", "Amplitude of phi1, phi2, phi3, eq (31)").start(rp.orientation_amplitude));
    let ref_orientation_frequency = t.add(
        par("reference.orientationFrequency", "rad/s", "Angular frequency of phi1, phi2, phi3, eq (31)").start(rp.orientation_frequency),
    );
    let ref_com_offset = t.add_vector(par("reference.comOffset", "m", "CoM offset r_o, eq (33)"), rp.com_offset.as_slice());
    let ref_yaw_rate = t.add(par("reference.yawRate", "rad/s", "Heading rate of phi4 = rate * t, eq (32)").start(rp.yaw_rate));
    let cond_max =
        t.add(par("guard.condMax", "1", "cond(J3) above which a damped inverse replaces J3^-1 (Assumption 1)").min(1.0).start(d.cond_max));
    let thrust_floor = t.add(par("guard.thrustFloor", "N", "Floor on |f_d| (Assumption 2)").min(0.0).start(d.thrust_floor));
    let robot = add_robot(&mut t);
    let robust_lag = t.add(
        par("robust.lagTimeConstant", "s", "Beyond the paper: time constant of the thrust/torque lag to compensate (0 = off)")
            .min(0.0)
            .start(0.0),
    );
    let robust_observer = t.add(
        par("robust.observerGain", "1/s", "Beyond the paper: bandwidth of the base-torque momentum observer (0 = off)").min(0.0).start(0.0),
    );
    let robust_sample_time =
        t.add(par("robust.sampleTime", "s", "Communication step the lag inversion assumes").min(1e-9).start(d.sample_time));
    let predict = t.add(Var::boolean("sampling.predict").parameter().start_bool(d.predict).describe(
        "When the outputs are read at a later communication point than the inputs were set (masters that exchange after \
         every FMU stepped: Jacobi), predict the state to the current time with the controller's model under the commands \
         it issued, and evaluate the law there. false: the outputs are the law at the inputs' time (FMI 2.0-conforming \
         Gauss-Seidel with the controller first). Inputs set at the current point are used as they are.",
    ));
    let predict_max_step = t.add(
        par("sampling.maxStep", "s", "Largest RK4 substep of the prediction (as the plant's integrator.maxStep)")
            .min(1e-9)
            .start(d.predict_max_step),
    );
    let correct_prediction = t.add(Var::boolean("sampling.correctPrediction").parameter().start_bool(d.correct_prediction).describe(
        "Add to each prediction what the last one missed: the measured minus the predicted velocity over its interval, a \
         generalized acceleration of the unmodelled forces (external wrenches, actuator lag, gyroscope), one interval old",
    ));
    let detect_order = t.add(Var::boolean("sampling.detectOrder").parameter().start_bool(true).describe(
        "Tell from the first 20 predictions whether the master applies the outputs over the step after the read (Jacobi: \
         keep predicting) or over the step before it (Gauss-Seidel, controller first: stop predicting, evaluate at the \
         inputs' time): the residual of each prediction regressed on the acceleration of the command change",
    ));
    let hold_steps = t.add(Var::integer("startup.holdSteps").parameter().min(0.0).max(1e6).start_int(1).describe(
        "Until the first valid state arrives after initialization, and for at most this many steps, inputs that are all \
                 zero (connections a master zero-initialises before its first exchange, as FMPy's simulate_ssp does) are \
                 replaced by the inputs' start values (the start state), with flag.startupHold and a warning; 0: an error at \
                 once, like any other input that is not a valid state",
    ));

    let out = |n: &str, u: &str, desc: &str| Var::real(n).output().unit(u).describe(desc).depends_on(&inputs);
    let thrust = t.add(out("thrust", "N", "Thrust command (saturated)"));
    let torque = t.add_vector(out("torque", "N.m", "Body torque command, body frame (saturated)"), &[0.0; 3]);
    let tau = t.add_vector(out("tau", "N.m", "Joint torque commands (saturated)"), &[0.0; 7]);
    let raw_thrust = t.add(out("raw.thrust", "N", "Thrust before saturation"));
    let raw_torque = t.add_vector(out("raw.torque", "N.m", "Body torque before saturation"), &[0.0; 3]);
    let raw_tau = t.add_vector(out("raw.tau", "N.m", "Joint torques before saturation"), &[0.0; 7]);
    let err_com = t.add_vector(out("err.com", "m", "CoM error x_g - x_d, world"), &[0.0; 3]);
    let err_r = t.add_vector(out("err.R", "1", "UAV attitude error e_R, eq (14)"), &[0.0; 3]);
    let err_omega = t.add_vector(out("err.omega", "rad/s", "Angular velocity error, body frame, eq (15)"), &[0.0; 3]);
    let err_y = t.add_vector(out("err.y", "1", "Task error y~ = [p_e - p_ed (m); e_o; q3 - q3d (rad)]"), &[0.0; 7]);
    let err_z = t.add_vector(out("err.z", "1", "Task velocity error z~, eq (18)"), &[0.0; 7]);
    let err_ee_position = t.add_vector(out("err.ee.position", "m", "End-effector position error, world"), &[0.0; 3]);
    let err_ee_angle = t.add(out("err.ee.angle", "rad", "End-effector orientation error angle"));
    let j3_cond = t.add(out("J3.cond", "1", "1-norm condition number of J3, |J3|_1 |J3^-1|_1"));
    let flag = |n: &str, desc: &str| Var::boolean(n).output().describe(desc).depends_on(&inputs);
    let flag_saturated = t.add(flag("flag.saturated", "A command is saturated"));
    let flag_singular = t.add(flag("flag.singular", "cond(J3) > guard.condMax: damped inverse in use"));
    let flag_zero_thrust = t.add(flag("flag.zeroThrust", "|f_d| < guard.thrustFloor: b3d held at the body z-axis"));
    let flag_heading = t.add(flag("flag.heading", "The heading b1d is parallel to b3d"));
    let rout = |n: &str, u: &str, desc: &str| Var::real(n).output().unit(u).describe(desc);
    let ref_ee_position = t.add_vector(rout("ref.ee.position", "m", "End-effector position reference x_ed, eq (28)"), &[0.0; 3]);
    let ref_ee_r = t.add_matrix(rout("ref.ee.R", "1", "End-effector orientation reference R_ed, eq (29)"), &I3);
    let ref_com_position = t.add_vector(rout("ref.com.position", "m", "CoM reference x_d, eq (33)"), &[0.0; 3]);
    let ref_yaw = t.add(rout("ref.yaw", "rad", "Heading reference phi4, eq (32)"));
    let robust_torque_estimate =
        t.add_vector(out("robust.torqueEstimate", "N.m", "Observer estimate of the unmodelled base torque, body frame"), &[0.0; 3]);
    let law_time = t.add(out("sampling.lawTime", "s", "Time of the state and reference the outputs were evaluated for"));
    let horizon = t.add(out("sampling.predictionHorizon", "s", "How far the measured state was predicted (0: used as it is)"));
    let flag_startup_hold =
        t.add(flag("flag.startupHold", "The inputs are not yet a valid state: the start state stands in (startup.holdSteps)"));
    let order_coefficient = t.add(out(
        "sampling.orderCoefficient",
        "1",
        "Regression coefficient of the prediction residual on the command change: about 0 for a Jacobi master, 1 for Gauss-Seidel",
    ));
    let flag_predicting = t.add(flag("flag.predicting", "Outputs read after a step are the law for the predicted state"));
    let vrs = Vrs {
        base_position,
        base_r,
        base_velocity,
        base_omega,
        q,
        qd,
        kx,
        dx,
        k_r,
        k_w,
        lambda_bar,
        ky,
        kz,
        limits,
        saturate,
        ref_center,
        ref_basic_amplitude,
        ref_basic_frequency,
        ref_drift,
        ref_agile_amplitude,
        ref_agile_frequency,
        ref_orientation_amplitude,
        ref_orientation_frequency,
        ref_com_offset,
        ref_yaw_rate,
        cond_max,
        thrust_floor,
        robot,
        thrust,
        torque,
        tau,
        raw_thrust,
        raw_torque,
        raw_tau,
        err_com,
        err_r,
        err_omega,
        err_y,
        err_z,
        err_ee_position,
        err_ee_angle,
        j3_cond,
        flag_saturated,
        flag_singular,
        flag_zero_thrust,
        flag_heading,
        ref_ee_position,
        ref_ee_r,
        ref_com_position,
        ref_yaw,
        robust_lag,
        robust_observer,
        robust_sample_time,
        robust_torque_estimate,
        predict,
        predict_max_step,
        correct_prediction,
        detect_order,
        hold_steps,
        law_time,
        horizon,
        flag_startup_hold,
        order_coefficient,
        flag_predicting,
    };
    (t, vrs)
}
