//! The 3D biped of the paper's Section IV: five links, point feet, nine DOF in single support
//! (stance-foot yaw and pitch passive), HZD control with Bézier virtual constraints and a
//! post-impact correction, and its restricted Poincaré maps over one stride.
//!
//! Layers, bottom up: [`crate::rbd`] (URDF, RNEA/CRBA on any revolute tree) →
//! [`model`] (feet, relabelling, mirror, impact) → [`constraints`] → [`dynamics`] (zero
//! dynamics and full-order closed loop as ODEs with events) → [`stride`] (steps, strides, the
//! map ρp(z, F_e), falls as typed outcomes) → [`gait`] (gait file, fixed points, Jacobians).

pub mod bezier;
pub mod constraints;
pub mod design;
pub mod dynamics;
pub mod event;
pub mod force;
pub mod gait;
pub mod leader;
pub mod library;
pub mod model;
pub mod report;
pub mod stride;
pub mod validated;

pub use dynamics::{ConstantForce, ExternalForce};
pub use gait::{Gait, GaitFile};
pub use model::Biped;
pub use stride::{Fell, Mode, StepOptions, stride};
