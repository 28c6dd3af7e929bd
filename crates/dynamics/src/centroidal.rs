//! Total mass and centre of mass.

use nalgebra::Vector3;

use crate::data::Data;
use crate::error::StateError;
use crate::kinematics::forward_kinematics;
use crate::model::Model;

/// Centre of mass in world (m). Writes `data.com`.
pub fn center_of_mass(model: &Model, data: &mut Data, q: &[f64]) -> Result<Vector3<f64>, StateError> {
    forward_kinematics(model, data, q)?;
    let mut h = Vector3::zeros();
    let mut m = 0.0;
    for (i, b) in model.bodies.iter().enumerate() {
        h += (data.body_position[i] + data.body_rotation[i] * b.com) * b.mass;
        m += b.mass;
    }
    data.com = if m > 0.0 { h / m } else { data.body_position[0] };
    Ok(data.com)
}
