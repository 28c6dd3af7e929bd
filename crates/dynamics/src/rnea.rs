//! Recursive Newton–Euler: inverse dynamics, bias forces and gravity, with the convention
//! M(q) v̇ + h(q, v) = τ (paper eq. 1 without the constraint and input terms).

use nalgebra::{DVector, Vector3};

use crate::data::Data;
use crate::error::StateError;
use crate::kinematics::{check_vector, forward_kinematics, forward_kinematics_vel};
use crate::model::Model;
use crate::spatial::{Force, Inertia, Motion};

/// Fills `data.inertia` with each body's spatial inertia; requires forward kinematics.
pub(crate) fn update_body_inertias(model: &Model, data: &mut Data) {
    for (i, b) in model.bodies.iter().enumerate() {
        let r = data.body_rotation[i];
        let c = data.body_offset[i] + r * b.com;
        let i_com = r * b.inertia * r.transpose();
        data.inertia[i] = Inertia::from_com(b.mass, &c, &i_com);
    }
}

/// Backward pass shared by the RNEA variants: body forces from accelerations `data.acceleration`
/// (with `with_velocity`, also the gyroscopic term v ×* I v), accumulated to the root and
/// projected on the joints into `out`.
fn backward_pass(model: &Model, data: &mut Data, with_velocity: bool, which: Output) {
    for i in 0..model.bodies.len() {
        let inertia = &data.inertia[i];
        let mut f = inertia.mul_motion(&data.acceleration[i]);
        if with_velocity {
            let tw = data.twist[i];
            f += tw.cross_force(&inertia.mul_motion(&tw));
        }
        data.force[i] = f;
    }
    let out = match which {
        Output::Tau => &mut data.tau,
        Output::Nle => &mut data.nle,
        Output::Gravity => &mut data.gravity_torque,
    };
    for i in (1..model.bodies.len()).rev() {
        let b = &model.bodies[i];
        let f = data.force[i];
        out[b.idx_v] = data.joint_motion[i].dot(&f);
        let p = b.parent.unwrap_or(0);
        data.force[p] += f;
    }
    let f0 = data.force[0];
    let n_body = data.body_rotation[0].transpose() * f0.n;
    for k in 0..3 {
        out[k] = f0.f[k];
        out[3 + k] = n_body[k];
    }
}

#[derive(Clone, Copy)]
enum Output {
    Tau,
    Nle,
    Gravity,
}

/// Spatial acceleration of the world that stands in for gravity: (0, −g).
fn gravity_motion(model: &Model) -> Motion {
    Motion { w: Vector3::zeros(), v: -model.gravity }
}

/// Inverse dynamics τ = M(q) v̇ + C(q, v) v + g(q) (dim nv, N·m or N; the base part is the world
/// force and the body-frame moment about the base origin). Writes `data.tau`.
pub fn rnea<'a>(model: &Model, data: &'a mut Data, q: &[f64], v: &[f64], a: &[f64]) -> Result<&'a DVector<f64>, StateError> {
    check_vector("a", a, model.nv)?;
    forward_kinematics_vel(model, data, q, v)?;
    update_body_inertias(model, data);
    let g = gravity_motion(model);
    let r0 = data.body_rotation[0];
    let base = Motion { w: r0 * Vector3::new(a[3], a[4], a[5]), v: Vector3::new(a[0], a[1], a[2]) };
    data.acceleration[0] = base + data.bias_acceleration[0] + g;
    for i in 1..model.bodies.len() {
        let b = &model.bodies[i];
        let p = b.parent.unwrap_or(0);
        // a_i = a_λ + S_i v̇_i + (v_i × S_i) q̇_i, the last term held in the bias accelerations.
        let own = data.bias_acceleration[i] + Motion { w: -data.bias_acceleration[p].w, v: -data.bias_acceleration[p].v };
        data.acceleration[i] = data.acceleration[p] + data.joint_motion[i].scaled(a[b.idx_v]) + own;
    }
    backward_pass(model, data, true, Output::Tau);
    Ok(&data.tau)
}

/// Bias forces h(q, v) = C(q, v) v + g(q) (dim nv), MuJoCo's `qfrc_bias`. Writes `data.nle`.
pub fn nonlinear_effects<'a>(model: &Model, data: &'a mut Data, q: &[f64], v: &[f64]) -> Result<&'a DVector<f64>, StateError> {
    forward_kinematics_vel(model, data, q, v)?;
    update_body_inertias(model, data);
    nonlinear_effects_from_kinematics(model, data);
    Ok(&data.nle)
}

/// h(q, v) from kinematics already computed at velocity level and body inertias already updated.
pub(crate) fn nonlinear_effects_from_kinematics(model: &Model, data: &mut Data) {
    let g = gravity_motion(model);
    for i in 0..model.bodies.len() {
        data.acceleration[i] = data.bias_acceleration[i] + g;
    }
    backward_pass(model, data, true, Output::Nle);
}

/// Generalized gravity g(q) (dim nv). Writes `data.gravity_torque`.
pub fn gravity<'a>(model: &Model, data: &'a mut Data, q: &[f64]) -> Result<&'a DVector<f64>, StateError> {
    forward_kinematics(model, data, q)?;
    update_body_inertias(model, data);
    let g = gravity_motion(model);
    for i in 0..model.bodies.len() {
        data.acceleration[i] = g;
    }
    backward_pass(model, data, false, Output::Gravity);
    Ok(&data.gravity_torque)
}

/// Kinetic energy ½ vᵀ M v (J), computed from body twists (independent of the mass matrix).
pub fn kinetic_energy(model: &Model, data: &mut Data, q: &[f64], v: &[f64]) -> Result<f64, StateError> {
    forward_kinematics_vel(model, data, q, v)?;
    update_body_inertias(model, data);
    let mut e = 0.0;
    for i in 0..model.bodies.len() {
        let tw = data.twist[i];
        let p: Force = data.inertia[i].mul_motion(&tw);
        e += 0.5 * tw.dot(&p);
    }
    Ok(e)
}
