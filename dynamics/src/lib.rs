//! Floating-base rigid-body dynamics of the aerial manipulator (helicopter + arm), pure math.
//!
//! Conventions (`docs/spec/control-law.md`): world z up, gravity `−g e3`; configuration
//! `(p_b, R_b, q)`; velocity `v = [v_b; ω_b; q̇]` with the base twist in the **body** frame
//! (Pinocchio's free-flyer convention). Spatial vectors are `[linear; angular]`.
//!
//! An immutable [`Model`] (from a URDF) and a reusable [`Data`] workspace, one algorithm per
//! module, in the style of Pinocchio. Sizes are const generics: `N` joints, `NV = N + 6`.
//! Call [`forward_kinematics`] first; then any of [`crba`], [`coriolis`], [`gravity`],
//! [`nonlinear_effects`], [`center_of_mass`], [`ee_jacobian`]; or [`forward_dynamics`].

pub mod aba;
pub mod com;
pub mod composite;
pub mod coriolis;
pub mod crba;
pub mod data;
pub mod forward_dynamics;
pub mod frame_jacobian;
pub mod gravity;
pub mod kinematics;
pub mod lie;
pub mod model;
pub mod payload;
pub mod rk4;
pub mod rnea;
pub mod scenario;
pub mod spatial;
pub mod state;
pub mod urdf;

pub use aba::{aba, aba_after_kinematics, BodyForce};
pub use com::{center_of_mass, center_of_mass_position_velocity, com_body, ComBody};
pub use coriolis::coriolis;
pub use crba::crba;
pub use data::Data;
pub use forward_dynamics::{add_wrench, ee_wrench, energy, forward_dynamics, kinetic_energy, SingularMassMatrix, Wrench};
pub use frame_jacobian::{ee_jacobian, frame_jacobian};
pub use gravity::gravity;
pub use kinematics::forward_kinematics;
pub use lie::integrate;
pub use model::{Body, BodyRef, Frame, Inertial, JointKind, Model};
pub use rk4::{rk4_step, rk4_step_timed};
pub use rnea::{nonlinear_effects, rnea};
pub use state::State;
pub use urdf::ModelError;

/// Number of arm joints of the KUKA LWR 4+.
pub const LWR_JOINTS: usize = 7;
/// The aerial manipulator: helicopter + 7-joint arm (13 velocities).
pub type AerialManipulator = Model<LWR_JOINTS, { LWR_JOINTS + 6 }>;
pub type AerialManipulatorData = Data<LWR_JOINTS, { LWR_JOINTS + 6 }>;
pub type AerialManipulatorState = State<LWR_JOINTS, { LWR_JOINTS + 6 }>;

/// The bundled URDF (`resources/aerial_manipulator.urdf`).
pub const BUNDLED_URDF: &str = include_str!("../../resources/aerial_manipulator.urdf");
/// Name of the end-effector frame in the bundled URDF.
pub const EE_FRAME: &str = "ee";
/// Default armature of scenario.md, kg m².
pub const DEFAULT_ARMATURE: f64 = 0.1;

impl AerialManipulator {
    /// The bundled aerial manipulator with the same armature on every joint.
    pub fn bundled(armature: f64) -> Result<Self, ModelError> {
        Self::from_urdf_str(BUNDLED_URDF, EE_FRAME, &nalgebra::SVector::repeat(armature))
    }
}
