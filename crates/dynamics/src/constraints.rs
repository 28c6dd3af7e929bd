//! Distance (loop-closure) constraints: φ_h(q), J_h(q) and J̇_h(q, v)·v (paper eq. 6).

use crate::data::{Data, KinematicsLevel};
use crate::error::StateError;
use crate::jacobian::{point_jacobian, point_jdot_v, point_velocity};
use crate::kinematics::point_position;
use crate::model::Model;

/// Evaluates every distance constraint ‖p_a − p_b‖ = L: residual φ = ‖p_a − p_b‖ − L (m) into
/// `data.constraint_residual`, Jacobian J = uᵀ(J_a − J_b) with u the unit vector from b to a into
/// `data.constraint_jacobian`, and, if velocity-level kinematics are current,
/// J̇v = uᵀ(J̇_a v − J̇_b v) + ‖Δṗ⊥‖² / ‖p_a − p_b‖ into `data.constraint_jdot_v` (the second term
/// is the derivative of u). Requires forward kinematics.
pub fn distance_constraints(model: &Model, data: &mut Data) -> Result<(), StateError> {
    debug_assert!(data.level >= KinematicsLevel::Position);
    let with_velocity = data.level >= KinematicsLevel::Velocity;
    for (k, c) in model.distance_constraints.iter().enumerate() {
        let pa = point_position(data, c.body_a, &c.point_a);
        let pb = point_position(data, c.body_b, &c.point_b);
        let d = pa - pb;
        let dist = d.norm();
        if dist < 1e-12 {
            return Err(StateError::DegenerateConstraint { index: k });
        }
        let u = d / dist;
        data.constraint_residual[k] = dist - c.length;
        let mut ja = std::mem::take(&mut data.jac_a);
        let mut jb = std::mem::take(&mut data.jac_b);
        let res = point_jacobian(model, data, c.body_a, &c.point_a, &mut ja)
            .and_then(|_| point_jacobian(model, data, c.body_b, &c.point_b, &mut jb));
        if res.is_ok() {
            for col in 0..model.nv {
                data.constraint_jacobian[(k, col)] =
                    u.x * (ja[(0, col)] - jb[(0, col)]) + u.y * (ja[(1, col)] - jb[(1, col)]) + u.z * (ja[(2, col)] - jb[(2, col)]);
            }
        }
        data.jac_a = ja;
        data.jac_b = jb;
        res?;
        if with_velocity {
            let dv = point_velocity(model, data, c.body_a, &c.point_a)? - point_velocity(model, data, c.body_b, &c.point_b)?;
            let da = point_jdot_v(model, data, c.body_a, &c.point_a)? - point_jdot_v(model, data, c.body_b, &c.point_b)?;
            let along = u.dot(&dv);
            data.constraint_jdot_v[k] = u.dot(&da) + (dv.norm_squared() - along * along) / dist;
        }
    }
    Ok(())
}
