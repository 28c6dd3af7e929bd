//! Forward kinematics: body placements, joint motion subspaces, twists and velocity-product
//! accelerations.

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

use crate::data::{Data, KinematicsLevel};
use crate::error::StateError;
use crate::model::{JointKind, Model};
use crate::spatial::Motion;

/// Checks a state vector's length and finiteness.
pub(crate) fn check_vector(what: &'static str, x: &[f64], expected: usize) -> Result<(), StateError> {
    if x.len() != expected {
        return Err(StateError::Length { what, expected, got: x.len() });
    }
    if let Some(index) = x.iter().position(|v| !v.is_finite()) {
        return Err(StateError::NonFinite { what, index });
    }
    Ok(())
}

/// Rotation matrix of the base quaternion q[3..7] = (w, x, y, z), normalised.
pub(crate) fn base_rotation(q: &[f64]) -> Result<Matrix3<f64>, StateError> {
    let quat = Quaternion::new(q[3], q[4], q[5], q[6]);
    let norm = quat.norm();
    if norm < 1e-9 {
        return Err(StateError::Quaternion { norm });
    }
    Ok(UnitQuaternion::new_unchecked(quat / norm).to_rotation_matrix().into_inner())
}

/// R_parent_joint · Rot(axis, θ), with a fast path for the z axis.
#[inline]
fn rotate_about(r: &Matrix3<f64>, axis: &Vector3<f64>, theta: f64) -> Matrix3<f64> {
    let (s, c) = theta.sin_cos();
    if axis.x == 0.0 && axis.y == 0.0 {
        let s = s * axis.z.signum();
        let c0 = r.column(0).into_owned();
        let c1 = r.column(1).into_owned();
        let mut out = *r;
        out.set_column(0, &(c0 * c + c1 * s));
        out.set_column(1, &(c1 * c - c0 * s));
        out
    } else {
        r * nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_unchecked(*axis), theta).into_inner()
    }
}

/// Computes every body's placement (`data.body_rotation`, `data.body_position`) and the joint
/// motion subspaces for configuration `q` (dim model.nq). Sets `data.level` to `Position`.
pub fn forward_kinematics(model: &Model, data: &mut Data, q: &[f64]) -> Result<(), StateError> {
    debug_assert!(data.fits(model));
    check_vector("q", q, model.nq)?;
    let r0 = base_rotation(q)?;
    data.body_rotation[0] = r0;
    data.body_position[0] = Vector3::new(q[0], q[1], q[2]);
    data.body_offset[0] = Vector3::zeros();
    for i in 1..model.bodies.len() {
        let b = &model.bodies[i];
        let p = b.parent.unwrap_or(0);
        let rp = data.body_rotation[p];
        let joint_rot = rp * b.placement_rotation;
        let offset = data.body_offset[p] + rp * b.placement_translation;
        let x = q[b.idx_q];
        let (rot, off, s) = match b.joint {
            JointKind::Revolute { axis } => {
                let a = joint_rot * axis;
                (rotate_about(&joint_rot, &axis, x), offset, Motion { w: a, v: offset.cross(&a) })
            }
            JointKind::Prismatic { axis } => {
                let a = joint_rot * axis;
                (joint_rot, offset + a * x, Motion { w: Vector3::zeros(), v: a })
            }
            JointKind::Free => (joint_rot, offset, Motion::ZERO),
        };
        data.body_rotation[i] = rot;
        data.body_offset[i] = off;
        data.body_position[i] = data.body_position[0] + off;
        data.joint_motion[i] = s;
    }
    data.level = KinematicsLevel::Position;
    Ok(())
}

/// [`forward_kinematics`] plus body twists (`data.twist`) and velocity-product accelerations
/// (`data.bias_acceleration`, the spatial acceleration at v̇ = 0 without gravity) for velocity
/// `v` (dim model.nv). Sets `data.level` to `Velocity`.
pub fn forward_kinematics_vel(model: &Model, data: &mut Data, q: &[f64], v: &[f64]) -> Result<(), StateError> {
    check_vector("v", v, model.nv)?;
    forward_kinematics(model, data, q)?;
    let r0 = data.body_rotation[0];
    let lin = Vector3::new(v[0], v[1], v[2]);
    let ang = r0 * Vector3::new(v[3], v[4], v[5]);
    data.twist[0] = Motion { w: ang, v: lin };
    // d/dt of the base twist at a fixed point coinciding with the base origin: ṗ × ω.
    data.bias_acceleration[0] = Motion { w: Vector3::zeros(), v: lin.cross(&ang) };
    for i in 1..model.bodies.len() {
        let b = &model.bodies[i];
        let p = b.parent.unwrap_or(0);
        let sq = data.joint_motion[i].scaled(v[b.idx_v]);
        let tw = data.twist[p] + sq;
        data.twist[i] = tw;
        data.bias_acceleration[i] = data.bias_acceleration[p] + tw.cross_motion(&sq);
    }
    data.level = KinematicsLevel::Velocity;
    Ok(())
}

/// World placement (rotation, position) of frame `frame`; requires [`forward_kinematics`].
pub fn frame_placement(model: &Model, data: &Data, frame: usize) -> Result<(Matrix3<f64>, Vector3<f64>), StateError> {
    let f = model.frames.get(frame).ok_or(StateError::Index { what: "frame", index: frame, len: model.frames.len() })?;
    let r = data.body_rotation[f.body];
    Ok((r * f.rotation, data.body_position[f.body] + r * f.translation))
}

/// World position of a point given in body `body`'s frame; requires [`forward_kinematics`].
#[inline]
pub fn point_position(data: &Data, body: usize, point: &Vector3<f64>) -> Vector3<f64> {
    data.body_position[body] + data.body_rotation[body] * point
}

/// Integrates a configuration along a constant velocity for `dt` seconds: the base position moves
/// by v_lin·dt (world), the base orientation by exp(ω_body·dt) applied on the right (body frame),
/// joints by v·dt. Writes `out` (dim model.nq).
pub fn integrate(model: &Model, q: &[f64], v: &[f64], dt: f64, out: &mut [f64]) -> Result<(), StateError> {
    check_vector("q", q, model.nq)?;
    check_vector("v", v, model.nv)?;
    if out.len() != model.nq {
        return Err(StateError::Length { what: "out", expected: model.nq, got: out.len() });
    }
    let quat = Quaternion::new(q[3], q[4], q[5], q[6]);
    let norm = quat.norm();
    if norm < 1e-9 {
        return Err(StateError::Quaternion { norm });
    }
    let rot = UnitQuaternion::new_unchecked(quat / norm) * UnitQuaternion::from_scaled_axis(Vector3::new(v[3], v[4], v[5]) * dt);
    for k in 0..3 {
        out[k] = q[k] + v[k] * dt;
    }
    out[3] = rot.w;
    out[4] = rot.i;
    out[5] = rot.j;
    out[6] = rot.k;
    for b in &model.bodies[1..] {
        out[b.idx_q] = q[b.idx_q] + v[b.idx_v] * dt;
    }
    Ok(())
}
