//! Rigid-body dynamics of fixed-base kinematic trees of revolute joints, loaded from URDF.
//!
//! * [`Model`] holds the tree in `f64` ([`Model::from_urdf_str`], [`Model::from_urdf_file`]);
//!   coordinate `i` is joint `i`, body `i` its child link, parents before children.
//! * [`Workspace`] is the preallocated per-scalar-type storage; the algorithms
//!   ([`mass_matrix`], [`rnea`], [`bias`], kinematics, energies, momenta, [`coriolis_matrix`])
//!   are generic over `T: nalgebra::RealField + Copy`, so `f64`, `num_dual::Dual64`,
//!   `HyperDual64`, … all work and give exact derivatives of every output.
//! * Equations of motion in single support: `D(q) q̈ + C(q, q̇) q̇ + G(q) = τ`, where
//!   [`rnea`] returns the left-hand side, [`bias`] returns `C q̇ + G`, [`gravity_torques`]
//!   returns `G = ∂V/∂q`.
//!
//! The maths (Featherstone, *Rigid Body Dynamics Algorithms*, 2008) is documented in
//! [`spatial`] (Plücker vectors in world coordinates) and [`algorithms`] (RNEA, CRBA,
//! Coriolis factorisation). The canonical robot is `models/biped3d.urdf`.

pub mod algorithms;
pub mod model;
pub mod spatial;
pub mod urdf;

pub use algorithms::{
    Workspace, angular_momentum_about, bias, body_origin, body_rotation, com, com_jacobian,
    com_jdot_qd, com_velocity, coriolis_matrix, forward_kinematics, gravity_torques,
    kinetic_energy, mass_matrix, mass_matrix_and_bias, point_jacobian, point_jdot_qd,
    point_position, point_velocity, potential_energy, rnea,
};
pub use model::{Body, Model, ModelError, rpy_to_matrix};

/// The canonical biped's URDF text (`models/biped3d.urdf`), embedded at compile time.
pub const BIPED3D_URDF: &str = include_str!("../../models/biped3d.urdf");

/// Load the canonical biped (`models/biped3d.urdf`).
pub fn biped3d() -> Model {
    Model::from_urdf_str(BIPED3D_URDF).expect("models/biped3d.urdf is valid")
}
