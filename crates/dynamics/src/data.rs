//! Every buffer the algorithms write, sized once by [`Data::new`].

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use crate::model::Model;
use crate::spatial::{Force, Inertia, Motion};

/// How far the kinematic quantities in [`Data`] are up to date.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum KinematicsLevel {
    /// Nothing computed yet.
    None,
    /// Placements and joint motion subspaces (from q).
    Position,
    /// Also body twists and velocity-product accelerations (from q and v).
    Velocity,
}

/// Workspace of one model: placements, spatial quantities and the outputs of every algorithm.
/// Spatial vectors use world axes about the base origin (see [`spatial`](crate::spatial)).
#[derive(Debug, Clone)]
pub struct Data {
    /// Which kinematic quantities are current.
    pub level: KinematicsLevel,
    /// World rotation of each body frame (dim model.bodies).
    pub body_rotation: Vec<Matrix3<f64>>,
    /// World position of each body frame origin, m (dim model.bodies).
    pub body_position: Vec<Vector3<f64>>,
    /// Body origin relative to the base origin, world axes, m (dim model.bodies).
    pub body_offset: Vec<Vector3<f64>>,
    /// Motion subspace of each non-root joint (entry 0 unused) (dim model.bodies).
    pub joint_motion: Vec<Motion>,
    /// Body twists (dim model.bodies).
    pub twist: Vec<Motion>,
    /// Velocity-product part of each body's spatial acceleration, i.e. its acceleration at v̇ = 0,
    /// without gravity (dim model.bodies).
    pub bias_acceleration: Vec<Motion>,
    /// Body spatial inertias (dim model.bodies).
    pub inertia: Vec<Inertia>,
    /// Composite (subtree) inertias (dim model.bodies).
    pub composite: Vec<Inertia>,
    /// Scratch spatial accelerations (dim model.bodies).
    pub(crate) acceleration: Vec<Motion>,
    /// Scratch spatial forces (dim model.bodies).
    pub(crate) force: Vec<Force>,
    /// Joint-space mass matrix M(q), armature included (dim nv × nv).
    pub mass_matrix: DMatrix<f64>,
    /// M⁻¹(q), from [`mass_matrix_inverse`](crate::minverse::mass_matrix_inverse) (dim nv × nv).
    pub mass_matrix_inverse: DMatrix<f64>,
    /// Scratch: the tree-sparse factor L of M = LᵀL, and L⁻¹ (dim nv × nv each).
    pub(crate) factor: DMatrix<f64>,
    pub(crate) factor_inverse: DMatrix<f64>,
    /// Parent dof of each velocity coordinate (`usize::MAX` for the root) (dim nv).
    pub(crate) dof_parent: Vec<usize>,
    /// Bias forces h(q, v) = C(q, v) v + g(q), with M v̇ + h = τ (dim nv).
    pub nle: DVector<f64>,
    /// Generalized gravity forces g(q) (dim nv).
    pub gravity_torque: DVector<f64>,
    /// Output of [`rnea`](crate::rnea::rnea): τ = M v̇ + h (dim nv).
    pub tau: DVector<f64>,
    /// Spring and damper generalized forces, −k(q − q_ref) − b v (dim nv).
    pub passive_torque: DVector<f64>,
    /// Distance-constraint residuals φ_h = ‖p_a − p_b‖ − L, m (dim model.distance_constraints).
    pub constraint_residual: DVector<f64>,
    /// Distance-constraint Jacobian J_h (dim n_constraints × nv).
    pub constraint_jacobian: DMatrix<f64>,
    /// Distance-constraint J̇_h v, m/s² (dim n_constraints).
    pub constraint_jdot_v: DVector<f64>,
    /// Centre of mass in world, m.
    pub com: Vector3<f64>,
    /// Scratch point Jacobians (dim 3 × nv each).
    pub(crate) jac_a: DMatrix<f64>,
    pub(crate) jac_b: DMatrix<f64>,
    pub(crate) nb: usize,
    pub(crate) nv: usize,
}

impl Data {
    /// Allocates every buffer for `model`. The only allocation the algorithms ever need.
    pub fn new(model: &Model) -> Data {
        let nb = model.bodies.len();
        let nv = model.nv;
        let nc = model.distance_constraints.len();
        Data {
            level: KinematicsLevel::None,
            body_rotation: vec![Matrix3::identity(); nb],
            body_position: vec![Vector3::zeros(); nb],
            body_offset: vec![Vector3::zeros(); nb],
            joint_motion: vec![Motion::ZERO; nb],
            twist: vec![Motion::ZERO; nb],
            bias_acceleration: vec![Motion::ZERO; nb],
            inertia: vec![Inertia::ZERO; nb],
            composite: vec![Inertia::ZERO; nb],
            acceleration: vec![Motion::ZERO; nb],
            force: vec![Force::ZERO; nb],
            mass_matrix: DMatrix::zeros(nv, nv),
            mass_matrix_inverse: DMatrix::zeros(nv, nv),
            factor: DMatrix::zeros(nv, nv),
            factor_inverse: DMatrix::zeros(nv, nv),
            dof_parent: crate::minverse::dof_parents(model),
            nle: DVector::zeros(nv),
            gravity_torque: DVector::zeros(nv),
            tau: DVector::zeros(nv),
            passive_torque: DVector::zeros(nv),
            constraint_residual: DVector::zeros(nc),
            constraint_jacobian: DMatrix::zeros(nc, nv),
            constraint_jdot_v: DVector::zeros(nc),
            com: Vector3::zeros(),
            jac_a: DMatrix::zeros(3, nv),
            jac_b: DMatrix::zeros(3, nv),
            nb,
            nv,
        }
    }

    /// Whether this workspace was sized for `model`.
    pub fn fits(&self, model: &Model) -> bool {
        self.nb == model.bodies.len() && self.nv == model.nv && self.constraint_residual.len() == model.distance_constraints.len()
    }
}
