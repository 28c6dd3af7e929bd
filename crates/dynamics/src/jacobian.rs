//! Point and frame Jacobians (world-aligned) and their J̇·v terms.

use nalgebra::{Dim, Matrix, StorageMut, Vector3, Vector6};

use crate::data::{Data, KinematicsLevel};
use crate::error::StateError;
use crate::model::Model;

fn check_body(model: &Model, body: usize) -> Result<(), StateError> {
    if body >= model.bodies.len() {
        return Err(StateError::Index { what: "body", index: body, len: model.bodies.len() });
    }
    Ok(())
}

fn check_shape<R: Dim, C: Dim, S: nalgebra::RawStorage<f64, R, C>>(
    out: &Matrix<f64, R, C, S>,
    rows: usize,
    nv: usize,
) -> Result<(), StateError> {
    if out.nrows() != rows {
        return Err(StateError::Length { what: "jacobian rows", expected: rows, got: out.nrows() });
    }
    if out.ncols() != nv {
        return Err(StateError::Length { what: "jacobian columns", expected: nv, got: out.ncols() });
    }
    Ok(())
}

/// Linear Jacobian of a point fixed in `body`, at `point` (body frame, m): ṗ = J v with ṗ in world
/// axes (dim 3 × nv). Matches MuJoCo's `mj_jac` (jacp). Requires forward kinematics (position level).
pub fn point_jacobian<R: Dim, C: Dim, S: StorageMut<f64, R, C>>(
    model: &Model,
    data: &Data,
    body: usize,
    point: &Vector3<f64>,
    out: &mut Matrix<f64, R, C, S>,
) -> Result<(), StateError> {
    check_body(model, body)?;
    check_shape(out, 3, model.nv)?;
    debug_assert!(data.level >= KinematicsLevel::Position);
    let r = data.body_offset[body] + data.body_rotation[body] * point;
    write_linear_columns(model, data, body, &r, out, 0);
    Ok(())
}

/// Writes the linear Jacobian of the point at offset `r` (from the base origin, world axes) of
/// `body` into rows `row..row + 3` of `out`, zeroing the columns of joints not supporting it.
fn write_linear_columns<R: Dim, C: Dim, S: StorageMut<f64, R, C>>(
    model: &Model,
    data: &Data,
    body: usize,
    r: &Vector3<f64>,
    out: &mut Matrix<f64, R, C, S>,
    row: usize,
) {
    for c in 0..model.nv {
        for k in 0..3 {
            out[(row + k, c)] = 0.0;
        }
    }
    let r0 = data.body_rotation[0];
    for k in 0..3 {
        out[(row + k, k)] = 1.0;
        // Base rotation about body axis k: (R e_k) × r.
        let col = r0.column(k).cross(r);
        for d in 0..3 {
            out[(row + d, 3 + k)] = col[d];
        }
    }
    for &j in &model.bodies[body].support[1..] {
        let s = &data.joint_motion[j];
        let col = s.point_velocity(r);
        let jv = model.bodies[j].idx_v;
        for d in 0..3 {
            out[(row + d, jv)] = col[d];
        }
    }
}

/// Frame Jacobian of a point fixed in `body`: rows 0–2 linear velocity of the point, rows 3–5
/// angular velocity of the body, both in world axes (dim 6 × nv; Pinocchio's
/// `LOCAL_WORLD_ALIGNED`, MuJoCo's jacp over jacr). Requires forward kinematics.
pub fn frame_jacobian<R: Dim, C: Dim, S: StorageMut<f64, R, C>>(
    model: &Model,
    data: &Data,
    body: usize,
    point: &Vector3<f64>,
    out: &mut Matrix<f64, R, C, S>,
) -> Result<(), StateError> {
    check_body(model, body)?;
    check_shape(out, 6, model.nv)?;
    let r = data.body_offset[body] + data.body_rotation[body] * point;
    write_linear_columns(model, data, body, &r, out, 0);
    for c in 0..model.nv {
        for k in 3..6 {
            out[(k, c)] = 0.0;
        }
    }
    let r0 = data.body_rotation[0];
    for k in 0..3 {
        for d in 0..3 {
            out[(3 + d, 3 + k)] = r0[(d, k)];
        }
    }
    for &j in &model.bodies[body].support[1..] {
        let w = data.joint_motion[j].w;
        let jv = model.bodies[j].idx_v;
        for d in 0..3 {
            out[(3 + d, jv)] = w[d];
        }
    }
    Ok(())
}

/// World velocity of a point fixed in `body` (m/s); requires velocity-level kinematics.
pub fn point_velocity(model: &Model, data: &Data, body: usize, point: &Vector3<f64>) -> Result<Vector3<f64>, StateError> {
    check_body(model, body)?;
    debug_assert!(data.level >= KinematicsLevel::Velocity);
    let r = data.body_offset[body] + data.body_rotation[body] * point;
    Ok(data.twist[body].point_velocity(&r))
}

/// J̇·v of a point fixed in `body`: its world acceleration when v̇ = 0 (m/s²), so that
/// p̈ = J v̇ + J̇ v. Requires velocity-level kinematics.
pub fn point_jdot_v(model: &Model, data: &Data, body: usize, point: &Vector3<f64>) -> Result<Vector3<f64>, StateError> {
    check_body(model, body)?;
    debug_assert!(data.level >= KinematicsLevel::Velocity);
    let r = data.body_offset[body] + data.body_rotation[body] * point;
    let tw = &data.twist[body];
    let c = &data.bias_acceleration[body];
    let pdot = tw.point_velocity(&r);
    // p̈ = a_O + α × r + ω × ṗ for a spatial acceleration (α, a_O) at a fixed point O.
    Ok(c.point_velocity(&r) + tw.w.cross(&pdot))
}

/// J̇·v of a frame fixed in `body` at `point`: [linear (as [`point_jdot_v`]); angular] (dim 6).
pub fn frame_jdot_v(model: &Model, data: &Data, body: usize, point: &Vector3<f64>) -> Result<Vector6<f64>, StateError> {
    let lin = point_jdot_v(model, data, body, point)?;
    let ang = data.bias_acceleration[body].w;
    Ok(Vector6::new(lin.x, lin.y, lin.z, ang.x, ang.y, ang.z))
}
