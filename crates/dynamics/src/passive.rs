//! Spring and damper generalized forces (Cassie's leaf springs and joint damping).

use nalgebra::DVector;

use crate::data::Data;
use crate::error::StateError;
use crate::kinematics::check_vector;
use crate::model::Model;

/// τ_passive = −k (q − q_ref) − b v for every non-root joint (N·m), zero on the base (dim nv).
/// Same sign convention as τ: M v̇ + h = τ + τ_passive. Matches MuJoCo's `qfrc_passive` for a model
/// with joint stiffness and damping only. Writes `data.passive_torque`.
pub fn passive_forces<'a>(model: &Model, data: &'a mut Data, q: &[f64], v: &[f64]) -> Result<&'a DVector<f64>, StateError> {
    check_vector("q", q, model.nq)?;
    check_vector("v", v, model.nv)?;
    for k in 0..6 {
        data.passive_torque[k] = 0.0;
    }
    for b in &model.bodies[1..] {
        let p = &model.dof[b.idx_v];
        data.passive_torque[b.idx_v] = -p.stiffness * (q[b.idx_q] - p.spring_reference) - p.damping * v[b.idx_v];
    }
    Ok(&data.passive_torque)
}
