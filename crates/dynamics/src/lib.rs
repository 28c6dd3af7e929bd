#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

pub mod cassie;
pub mod centroidal;
pub mod constraints;
pub mod crba;
pub mod data;
pub mod error;
pub mod jacobian;
pub mod kinematics;
pub mod minverse;
pub mod model;
pub mod passive;
pub mod rnea;
pub mod spatial;

pub use cassie::Cassie;
pub use centroidal::center_of_mass;
pub use constraints::distance_constraints;
pub use crba::crba;
pub use data::{Data, KinematicsLevel};
pub use error::{ModelBuildError, StateError};
pub use jacobian::{frame_jacobian, frame_jdot_v, point_jacobian, point_jdot_v, point_velocity};
pub use kinematics::{forward_kinematics, forward_kinematics_vel, frame_placement, integrate, point_position};
pub use minverse::mass_matrix_inverse;
pub use model::{Body, DistanceConstraint, Frame, JointKind, JointProperties, Model};
pub use passive::passive_forces;
pub use rnea::{gravity, kinetic_energy, nonlinear_effects, rnea};

/// Everything one control tick needs from the model at (q, v), in one pass: placements, twists
/// and velocity-product accelerations, the mass matrix (`data.mass_matrix`), the bias forces
/// (`data.nle`) and the distance constraints (`data.constraint_*`). Point and frame Jacobians can
/// then be read with [`point_jacobian`] and [`point_jdot_v`] without recomputing kinematics.
pub fn compute_all_terms(model: &Model, data: &mut Data, q: &[f64], v: &[f64]) -> Result<(), StateError> {
    forward_kinematics_vel(model, data, q, v)?;
    rnea::update_body_inertias(model, data);
    crba::crba_from_kinematics(model, data);
    rnea::nonlinear_effects_from_kinematics(model, data);
    distance_constraints(model, data)
}
