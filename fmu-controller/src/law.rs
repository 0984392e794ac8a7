//! The complete law: dynamics quantities → decoupling (3)–(7) → CoM loop (10)–(13) →
//! attitude (14)–(16) → task (17)–(20) → assembly (8), (22) → saturation.

use crate::attitude::{attitude_control, AttitudeGains, AttitudeOut};
use crate::com_control::{com_control, ComGains, ComOut};
use crate::decoupling::{decouple, decouple_closed_form, Decoupling};
use crate::orientation::{orientation_error, OrientationError};
use crate::predict::{predict, Actuation, PredictError};
use crate::reference::{RefSample, ReferenceParams};
use crate::robust::{RobustParams, RobustState};
use crate::task::{TaskJacobian, Q3};
use crate::types::*;
use dynamics::*;

/// Task gains (Table II).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TaskGains {
    pub ky: V7,
    pub kz: M7,
}

impl Default for TaskGains {
    fn default() -> Self {
        TaskGains { ky: V7::from_column_slice(&[30.0, 30.0, 30.0, 10.0, 10.0, 10.0, 7.0]), kz: M7::identity() * 30.0 }
    }
}

/// Table I limits.
pub use dynamics::scenario::Limits;

#[derive(Clone, Debug, PartialEq)]
pub struct ControllerParams {
    pub com: ComGains,
    pub attitude: AttitudeGains,
    pub task: TaskGains,
    pub limits: Limits,
    pub saturate: bool,
    pub reference: ReferenceParams,
    /// Above this 1-norm condition number of J3, a damped inverse replaces J3⁻¹ (Assumption 1).
    pub cond_max: f64,
    /// Floor on ‖f_d‖, N (Assumption 2).
    pub thrust_floor: f64,
    /// Beyond the paper: lag compensation and base-torque observer (off by default).
    pub robust: RobustParams,
    /// The sample time the lag inversion assumes, s.
    pub sample_time: f64,
    /// Predict the state to the current time when the inputs are older (Jacobi masters).
    pub predict: bool,
    /// Largest RK4 substep of that prediction, s (the plant's `integrator.maxStep`).
    pub predict_max_step: f64,
    /// Add the last prediction's residual (what the model lacked) to the next prediction.
    pub correct_prediction: bool,
}

impl Default for ControllerParams {
    fn default() -> Self {
        ControllerParams {
            com: ComGains::default(),
            attitude: AttitudeGains::default(),
            task: TaskGains::default(),
            limits: Limits::default(),
            saturate: true,
            reference: ReferenceParams::default(),
            cond_max: 1e4,
            thrust_floor: 1.0,
            robust: RobustParams::default(),
            sample_time: 1e-3,
            predict: true,
            predict_max_step: 1e-3,
            correct_prediction: true,
        }
    }
}

/// Everything one evaluation produces (commands, errors, references, flags).
#[derive(Clone, Debug)]
pub struct ControlOutput {
    /// Saturated commands.
    pub thrust: f64,
    pub torque: V3,
    pub tau: V7,
    /// The generalized force `Tᵀu' = [f e3; μ; τ]` before saturation (entries 0, 1 vanish).
    pub generalized: V13,
    pub saturated: bool,
    pub singular: bool,
    pub thrust_guard: bool,
    pub heading_guard: bool,
    pub cond_j3: f64,
    pub reference: RefSample,
    pub com: ComOut,
    pub attitude: AttitudeOut,
    pub orientation: OrientationError,
    /// Task error `ỹ`, its rate, `z̃`, `z_d`, `ż_d`, `ρ`.
    pub y_err: V7,
    pub y_err_dot: V7,
    pub z_err: V7,
    pub z_d: V7,
    pub z_d_dot: V7,
    pub rho: V7,
    pub ee_position: V3,
    pub ee_r: M3,
    /// `J3` (its conditioning is reported).
    pub j3: M7,
}

/// The task-space matrices of (17)–(19) in dense form (diagnostics and tests; the law
/// itself only forms their products with vectors).
#[derive(Clone, Debug)]
pub struct TaskMatrices {
    pub j1: M7x3,
    pub j2: M7x3,
    pub j3: M7,
    pub dj1: M7x3,
    pub dj2: M7x3,
    pub dj3: M7,
    pub lambda33: M7,
    pub gamma33: M7,
    pub decoupling: Decoupling,
}

/// The controller: an immutable model and parameters, and a preallocated workspace.
pub struct Controller {
    pub model: AerialManipulator,
    pub params: ControllerParams,
    /// What the robustification carries between samples (untouched when it is off).
    pub robust: RobustState,
    data: Box<AerialManipulatorData>,
    lambda_bar_inv: M3,
}

/// Why an evaluation failed (never NaN out: the caller reports it).
#[derive(Clone, Debug, PartialEq)]
pub enum ControlError {
    NonFiniteState,
    SingularMassMatrix,
    NonFiniteOutput,
}

impl std::fmt::Display for ControlError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ControlError::NonFiniteState => write!(f, "the measured state is not finite"),
            ControlError::SingularMassMatrix => write!(f, "the mass matrix or Λ is not positive definite"),
            ControlError::NonFiniteOutput => write!(f, "the control law produced a non-finite value"),
        }
    }
}

impl Controller {
    pub fn new(model: AerialManipulator, params: ControllerParams) -> Option<Self> {
        let lambda_bar_inv = params.attitude.lambda_bar.try_inverse()?;
        let data = Box::new(AerialManipulatorData::new(&model));
        Some(Controller { model, params, robust: RobustState::default(), data, lambda_bar_inv })
    }

    /// The dynamics quantities and the decoupling at state `x` (also used by the tests).
    pub fn decoupling(&mut self, x: &AerialManipulatorState) -> Option<Decoupling> {
        self.dynamics_quantities(x);
        decouple(&self.model, &self.data)
    }

    /// FK, M, C, CoM quantities and the end-effector Jacobians at `x`.
    fn dynamics_quantities(&mut self, x: &AerialManipulatorState) {
        let (model, data) = (&self.model, &mut *self.data);
        forward_kinematics(model, data, x);
        crba(model, data);
        coriolis(model, data);
        center_of_mass(model, data);
        ee_jacobian(model, data);
    }

    pub fn data(&self) -> &AerialManipulatorData {
        &self.data
    }

    /// Advances the robustification's state over a held sample (call once per step, after
    /// the evaluation whose commands were applied).
    pub fn advance(&mut self, h: f64) {
        let p = self.params.robust;
        self.robust.advance(&p, h);
    }

    /// The state `dt` after `x0` under the commands issued for that interval (thrust, body
    /// torques, joint torques as output), through the actuators' limits, the controller's
    /// actuator model and the observer's base-torque estimate when those are on, plus the
    /// generalized acceleration `residual` ([`crate::predict`]). The robustification's
    /// state must be the one at `x0`'s time.
    pub fn predict(
        &mut self,
        x0: &AerialManipulatorState,
        dt: f64,
        thrust: f64,
        torque: &V3,
        tau: &V7,
        residual: &V13,
    ) -> Result<AerialManipulatorState, PredictError> {
        let (p, rs) = (&self.params, &self.robust);
        let l = &p.limits;
        let u = Actuation {
            // (max then min: never panics, whatever the limits)
            thrust: thrust.max(l.thrust_min).min(l.thrust_max),
            torque: V3::from_fn(|k, _| torque[k].max(-l.torque[k]).min(l.torque[k])),
            tau: V7::from_fn(|k, _| tau[k].max(-l.tau[k]).min(l.tau[k])),
            lag: match rs.applied {
                Some(a) if p.robust.lag_time_constant > 0.0 => Some((p.robust.lag_time_constant, a)),
                _ => None,
            },
            base_torque: if p.robust.observer_gain > 0.0 { rs.estimate } else { V3::zeros() },
            residual: *residual,
        };
        predict(&self.model, &mut self.data, x0, dt, p.predict_max_step, &u)
    }

    /// `J = J_task S`, `J̇ = J̇_task S + J_task Ṡ`, `Λ33`, `Γ33` at `x`, as matrices.
    pub fn task_matrices(&mut self, x: &AerialManipulatorState) -> Option<TaskMatrices> {
        let d = self.decoupling(x)?;
        let data = &*self.data;
        let tj = TaskJacobian { jee: &data.jee, djee: &data.djee };
        let (jt, djt) = (tj.dense(), tj.dot_dense());
        let zt = d.z.transpose();
        Some(TaskMatrices {
            j1: jt * d.s1,
            j2: jt * d.s2,
            j3: jt * zt,
            dj1: djt * d.s1 + jt * d.s1dot,
            dj2: djt * d.s2 + jt * d.s2dot,
            dj3: djt * zt + jt * d.zdot.transpose(),
            lambda33: d.lambda33,
            gamma33: d.gamma33,
            decoupling: d,
        })
    }

    /// One evaluation of the law at time `t` for the measured state `x`.
    pub fn evaluate(&mut self, t: f64, x: &AerialManipulatorState) -> Result<ControlOutput, ControlError> {
        if !x.is_finite() {
            return Err(ControlError::NonFiniteState);
        }
        self.dynamics_quantities(x);
        let p = &self.params;
        let data = &*self.data;
        let d = decouple_closed_form(&self.model, data).ok_or(ControlError::SingularMassMatrix)?;
        let m = self.model.total_mass;
        let r = p.reference.eval(t);
        let (r_b, w_b) = (x.r, x.omega_b());
        // CoM loop and desired attitude
        let com = com_control(&p.com, m, self.model.gravity, &data.com, &data.com_velocity, &r_b, &w_b, &r, p.thrust_floor);
        // products with C: only with vectors (Γ = Sᵀ(MṠ + CS), control-law.md)
        let x2 = d.s2 * w_b; // S2 ω_b
        let c_x2 = data.c * x2;
        let ct_x2 = data.c.tr_mul(&x2);
        let gamma22_w = d.s2.tr_mul(&c_x2); // Γ22 ω_b = S2ᵀ C S2 ω_b
                                            // attitude (16)
        let mut att = attitude_control(
            &p.attitude,
            &self.lambda_bar_inv,
            &r_b,
            &w_b,
            &com.r_d,
            &com.big_omega_d,
            &com.big_omega_d_dot,
            &d.lambda22,
            &gamma22_w,
        );
        // beyond the paper: cancel the observed base torque in (16)
        let p_b = d.lambda22 * w_b;
        if p.robust.observer_gain > 0.0 {
            let p0 = *self.robust.p0.get_or_insert(p_b);
            self.robust.estimate = (p_b - p0 - self.robust.integral) * p.robust.observer_gain;
            att.u2 -= self.robust.estimate;
        }
        // task (17)–(20)
        let tj = TaskJacobian { jee: &data.jee, djee: &data.djee };
        // J3 = J_task Zᵀ as a matrix; J1, J2, J̇ only through their products with vectors
        // (S1 = [R_bᵀ; 0; 0], Ṡ1 = [−hat(ω_b) R_bᵀ; 0; 0], S3 = Zᵀ, Ṡ3 = Żᵀ)
        let j3 = tj.times_zt(&d.j_rg);
        let rbt = r_b.transpose();
        let j1_times = |a: &V3| tj.times_linear(&(rbt * a));
        let dj1_times = |a: &V3| {
            let b = rbt * a;
            tj.dot_times_linear(&b) - tj.times_linear(&w_b.cross(&b))
        };
        let j2_times = |a: &V3| tj.times(&(d.s2 * a));
        // J̇2 ω_b = J̇_task S2 ω_b + J_task Ṡ2 ω_b, Ṡ2 ω_b = M⁻¹J_bωᵀ Λ̇22 ω_b − M⁻¹ Ṁ S2 ω_b
        let mdot_x2 = c_x2 + ct_x2;
        let s2dot_w = d.s2dot_times(&mdot_x2);
        let dj2_w = tj.dot_times(&x2) + tj.times(&s2dot_w);
        let ydot = tj.times(&x.v); // [ṗ_e; ω_e; q̇3]
        let ori = orientation_error(&data.ee_r, &r.r_ed, &ydot.fixed_rows::<3>(3).into_owned(), &r.w_ed);
        let mut y_err = V7::zeros();
        y_err.fixed_rows_mut::<3>(0).copy_from(&(data.ee_p - r.x_ed[0]));
        y_err.fixed_rows_mut::<3>(3).copy_from(&ori.e);
        y_err[6] = x.q[2];
        let mut yd_dot = V7::zeros();
        yd_dot.fixed_rows_mut::<3>(0).copy_from(&r.x_ed[1]);
        yd_dot.fixed_rows_mut::<3>(3).copy_from(&r.w_ed);
        let mut yd_ddot = V7::zeros();
        yd_ddot.fixed_rows_mut::<3>(0).copy_from(&r.x_ed[2]);
        yd_ddot.fixed_rows_mut::<3>(3).copy_from(&r.dw_ed);
        let mut y_err_dot = V7::zeros();
        y_err_dot.fixed_rows_mut::<3>(0).copy_from(&(ydot.fixed_rows::<3>(0) - r.x_ed[1]));
        y_err_dot.fixed_rows_mut::<3>(3).copy_from(&ori.e_dot);
        y_err_dot[6] = x.v[Q3];
        let ky = &p.task.ky;
        let rho = d.rho(&x.v);
        let z = j3 * rho;
        let v_g = data.com_velocity;
        let z_d = yd_dot - j1_times(&v_g) - tj.times(&x2) - ky.component_mul(&y_err);
        let z_err = z - z_d;
        let z_d_dot = yd_ddot - j1_times(&com.a_g) - dj1_times(&v_g) - j2_times(&att.w_b_dot_cmd) - dj2_w - ky.component_mul(&y_err_dot);
        // J3⁻¹ (Assumption 1): LU inverse, its 1-norm condition number; a damped inverse
        // when ill-conditioned (or singular)
        let inv = j3.lu().try_inverse();
        let norm1 = |m: &M7| (0..7).map(|j| m.column(j).abs().sum()).fold(0.0, f64::max);
        let cond_j3 = inv.as_ref().map_or(f64::INFINITY, |i| norm1(&j3) * norm1(i));
        let singular = !(cond_j3 <= p.cond_max);
        let j3inv = match inv {
            Some(i) if !singular => i,
            _ => {
                let lam2 = (norm1(&j3) / p.cond_max).powi(2);
                (j3.transpose() * j3 + M7::identity() * lam2).try_inverse().unwrap_or_else(M7::zeros) * j3.transpose()
            }
        };
        // u3 = J3ᵀ(Λ_z ż_d + Γ_z z_d − K_z z̃) = Λ33 J3⁻¹ ż_d + (Γ33 − Λ33 J3⁻¹ J̇3) J3⁻¹ z_d − J3ᵀ K_z z̃
        let w1 = j3inv * z_d;
        // J̇3 w1 = J̇_task Zᵀ w1 + J_task Żᵀ w1 ; Γ33 w1 = Z C Zᵀ w1 + Z M Żᵀ w1
        let (zt_w1, zdt_w1) = (d.zt_times(&w1), d.zdot_t_times(&w1));
        let dj3_w1 = tj.dot_times(&zt_w1) + tj.times(&zdt_w1);
        let gamma33_w1 = d.z_times(&(data.c * zt_w1 + data.m * zdt_w1));
        let u3 = d.lambda33 * (j3inv * z_d_dot - j3inv * dj3_w1) + gamma33_w1 - j3.transpose() * (p.task.kz * z_err);
        // (8) and (22): generalized force Tᵀu' = J_gᵀu'1 + J_bωᵀu'2 + Nᵀu'3
        let up1 = r_b * V3::z() * com.u1;
        let gamma23_rho = d.s2.tr_mul(&(data.c * d.zt_times(&rho))); // Γ23 ρ = S2ᵀ C Zᵀ ρ
        let gamma23t_w = d.z_times(&ct_x2); // Γ23ᵀ ω_b = Z Cᵀ S2 ω_b
        let up2 = gamma23_rho + att.u2;
        let up3 = -gamma23t_w + u3;
        let mut gen = data.jcom.transpose() * up1 + d.n_transpose_times(&up3);
        for k in 0..3 {
            gen[3 + k] += up2[k];
        }
        if !gen.iter().all(|v| v.is_finite()) {
            return Err(ControlError::NonFiniteOutput);
        }
        // beyond the paper: invert the actuator lag on thrust and body torques
        let desired = [gen[2], gen[3], gen[4], gen[5]];
        let cmd = self.robust.invert(&p.robust, p.sample_time, desired);
        gen[2] = cmd[0];
        gen[3] = cmd[1];
        gen[4] = cmd[2];
        gen[5] = cmd[3];
        // saturation to the actuator limits
        let l = &p.limits;
        let mut sat = false;
        let mut clamp = |v: f64, lo: f64, hi: f64| {
            if p.saturate && (v < lo || v > hi) {
                sat = true;
                v.clamp(lo, hi)
            } else {
                v
            }
        };
        let thrust = clamp(gen[2], l.thrust_min, l.thrust_max);
        let torque = V3::from_fn(|k, _| clamp(gen[3 + k], -l.torque[k], l.torque[k]));
        let tau = V7::from_fn(|k, _| clamp(gen[6 + k], -l.tau[k], l.tau[k]));
        // what the actuators will do over the next sample, for the actuator model and observer
        self.robust.pending_command = [thrust, torque[0], torque[1], torque[2]];
        if p.robust.observer_gain > 0.0 {
            // with the lag model on, the actuator model's estimate; otherwise the command itself
            let pending = self.robust.pending_command;
            let applied = if p.robust.lag_time_constant > 0.0 { self.robust.applied.unwrap_or(pending) } else { pending };
            let mut f = V13::zeros();
            f[2] = applied[0];
            f[3] = applied[1];
            f[4] = applied[2];
            f[5] = applied[3];
            f.fixed_rows_mut::<7>(6).copy_from(&tau);
            let u2_applied = d.s2.tr_mul(&f);
            // Γ22ᵀ ω_b = S2ᵀ Cᵀ S2 ω_b
            self.robust.pending_rate = d.s2.tr_mul(&ct_x2) - gamma23_rho + u2_applied + self.robust.estimate;
        }
        Ok(ControlOutput {
            thrust,
            torque,
            tau,
            generalized: gen,
            saturated: sat,
            singular,
            thrust_guard: com.thrust_guard,
            heading_guard: com.heading_guard,
            cond_j3,
            reference: r,
            com,
            attitude: att,
            orientation: ori,
            y_err,
            y_err_dot,
            z_err,
            z_d,
            z_d_dot,
            rho,
            ee_position: data.ee_p,
            ee_r: data.ee_r,
            j3,
        })
    }
}
