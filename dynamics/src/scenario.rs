//! Numbers of the paper's validation scenario (`docs/spec/scenario.md`, Table I) that
//! several crates share: the hover state and the actuator limits.

/// Initial joint angles of the hover state, degrees.
pub const HOVER_Q_DEG: [f64; 7] = [-30.22, 12.43, 0.0, 102.49, 17.11, 112.68, 3.92];
/// Initial base origin of the hover state, m (level, heading 0, at rest).
pub const HOVER_BASE_POSITION: [f64; 3] = [0.3020, -0.5262, 2.0225];
/// Table I: thrust limits, N.
pub const THRUST_MIN: f64 = 0.0;
pub const THRUST_MAX: f64 = 980.6;
/// Table I: body torque limit per axis, N m.
pub const TORQUE_MAX: f64 = 200.0;
/// Table I: joint torque limits, N m.
pub const TAU_MAX: [f64; 7] = [165.0, 165.0, 70.0, 70.0, 70.0, 30.0, 30.0];
/// Rotor gyroscope of the disturbed case: spin inertia of a 1.3 kg, 2.54 m blade about its
/// centre (kg m²), speed (rad/s), and the ±12° tilt of the spin axes about body x.
pub const ROTOR_INERTIA: f64 = 1.3 * 2.54 * 2.54 / 12.0;
pub const ROTOR_SPEED: f64 = 26.0 * std::f64::consts::PI;
pub const ROTOR_TILT_DEG: f64 = 12.0;

/// Hover joint angles, rad.
pub fn hover_q() -> [f64; 7] {
    HOVER_Q_DEG.map(f64::to_radians)
}

/// Spin axis (body frame) of rotor `k` (0 or 1): body z tilted by ±12° about body x.
pub fn rotor_axis(k: usize) -> [f64; 3] {
    let t = ROTOR_TILT_DEG.to_radians() * if k == 0 { 1.0 } else { -1.0 };
    [0.0, -t.sin(), t.cos()]
}

/// Actuator limits of Table I (the plant clamps to them, the controller saturates to them).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    pub thrust_min: f64,
    pub thrust_max: f64,
    /// Per-axis |body torque| limit, N m.
    pub torque: nalgebra::Vector3<f64>,
    /// |joint torque| limits, N m.
    pub tau: nalgebra::SVector<f64, 7>,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            thrust_min: THRUST_MIN,
            thrust_max: THRUST_MAX,
            torque: nalgebra::Vector3::repeat(TORQUE_MAX),
            tau: nalgebra::SVector::from(TAU_MAX),
        }
    }
}
