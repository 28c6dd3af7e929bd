//! Point and frame Jacobians and J̇·v against central finite differences.
#![allow(clippy::unwrap_used, clippy::expect_used)]
mod common;

use dynamics::{
    Data, forward_kinematics, forward_kinematics_vel, frame_jacobian, frame_jdot_v, frame_placement, point_jacobian, point_jdot_v,
    point_position,
};
use nalgebra::{DMatrix, Matrix3, Vector3};

const H: f64 = 1e-6;

fn position(model: &dynamics::Model, data: &mut Data, q: &[f64], body: usize, p: &Vector3<f64>) -> Vector3<f64> {
    forward_kinematics(model, data, q).unwrap();
    point_position(data, body, p)
}

fn jv(model: &dynamics::Model, data: &mut Data, q: &[f64], v: &[f64], body: usize, p: &Vector3<f64>) -> Vector3<f64> {
    forward_kinematics(model, data, q).unwrap();
    let mut j = DMatrix::zeros(3, model.nv);
    point_jacobian(model, data, body, p, &mut j).unwrap();
    let r = &j * nalgebra::DVector::from_column_slice(v);
    Vector3::new(r[0], r[1], r[2])
}

#[test]
fn point_jacobian_matches_finite_differences_of_position() {
    let cassie = common::cassie();
    let model = &cassie.model;
    let mut data = Data::new(model);
    let mut rng = common::rng(10);
    for _ in 0..50 {
        let (q, v) = common::random_state(model, &mut rng);
        for body in 0..model.bodies.len() {
            let p = Vector3::from_column_slice(&common::random_vector(3, &mut rng)) * 0.2;
            let qp = common::step(model, &q, &v, H);
            let qm = common::step(model, &q, &v, -H);
            let fd = (position(model, &mut data, &qp, body, &p) - position(model, &mut data, &qm, body, &p)) / (2.0 * H);
            let an = jv(model, &mut data, &q, &v, body, &p);
            assert!((fd - an).amax() < 1e-7 * (1.0 + an.amax()), "body {body}: J v {an} vs fd {fd}");
        }
    }
}

#[test]
fn point_jdot_v_matches_finite_differences_of_jacobian() {
    let cassie = common::cassie();
    let model = &cassie.model;
    let mut data = Data::new(model);
    let mut rng = common::rng(11);
    for _ in 0..50 {
        let (q, v) = common::random_state(model, &mut rng);
        for body in 0..model.bodies.len() {
            let p = Vector3::from_column_slice(&common::random_vector(3, &mut rng)) * 0.2;
            // d/dt (J(q) v) along q̇ = v with v held constant.
            let qp = common::step(model, &q, &v, H);
            let qm = common::step(model, &q, &v, -H);
            let fd = (jv(model, &mut data, &qp, &v, body, &p) - jv(model, &mut data, &qm, &v, body, &p)) / (2.0 * H);
            forward_kinematics_vel(model, &mut data, &q, &v).unwrap();
            let an = point_jdot_v(model, &data, body, &p).unwrap();
            assert!((fd - an).amax() < 1e-6 * (1.0 + an.amax()), "body {body}: J̇v {an} vs fd {fd}");
        }
    }
}

#[test]
fn frame_jacobian_angular_rows_match_finite_differences_of_rotation() {
    let cassie = common::cassie();
    let model = &cassie.model;
    let mut data = Data::new(model);
    let mut rng = common::rng(12);
    let mut j = DMatrix::zeros(6, model.nv);
    for _ in 0..30 {
        let (q, v) = common::random_state(model, &mut rng);
        for frame in 0..model.frames.len() {
            let f = &model.frames[frame];
            let rot = |data: &mut Data, q: &[f64]| -> Matrix3<f64> {
                forward_kinematics(model, data, q).unwrap();
                frame_placement(model, data, frame).unwrap().0
            };
            let rp = rot(&mut data, &common::step(model, &q, &v, H));
            let rm = rot(&mut data, &common::step(model, &q, &v, -H));
            let r0 = rot(&mut data, &q);
            // Ṙ Rᵀ = [ω]× (world angular velocity).
            let w = ((rp - rm) / (2.0 * H)) * r0.transpose();
            let w_fd = Vector3::new(w[(2, 1)] - w[(1, 2)], w[(0, 2)] - w[(2, 0)], w[(1, 0)] - w[(0, 1)]) * 0.5;
            frame_jacobian(model, &data, f.body, &f.translation, &mut j).unwrap();
            let w_an = j.rows(3, 3) * nalgebra::DVector::from_column_slice(&v);
            assert!((w_an - w_fd).amax() < 1e-7 * (1.0 + w_fd.amax()), "frame {}", f.name);
            // The frame's angular J̇v is the body's angular bias acceleration: check by differences.
            let jw = |data: &mut Data, q: &[f64]| {
                forward_kinematics(model, data, q).unwrap();
                let mut jj = DMatrix::zeros(6, model.nv);
                frame_jacobian(model, data, f.body, &f.translation, &mut jj).unwrap();
                let r = jj.rows(3, 3) * nalgebra::DVector::from_column_slice(&v);
                Vector3::new(r[0], r[1], r[2])
            };
            let fd = (jw(&mut data, &common::step(model, &q, &v, H)) - jw(&mut data, &common::step(model, &q, &v, -H))) / (2.0 * H);
            forward_kinematics_vel(model, &mut data, &q, &v).unwrap();
            let an = frame_jdot_v(model, &data, f.body, &f.translation).unwrap();
            let an_w = Vector3::new(an[3], an[4], an[5]);
            assert!((an_w - fd).amax() < 1e-6 * (1.0 + fd.amax()), "frame {} angular J̇v {an_w} vs {fd}", f.name);
        }
    }
}

#[test]
fn jacobians_reject_wrong_output_shape_and_body() {
    let cassie = common::cassie();
    let model = &cassie.model;
    let mut data = Data::new(model);
    forward_kinematics(model, &mut data, cassie.keyframe("stand").unwrap()).unwrap();
    let mut bad = DMatrix::zeros(3, 21);
    assert!(point_jacobian(model, &data, 1, &Vector3::zeros(), &mut bad).is_err());
    let mut ok = DMatrix::zeros(3, 22);
    assert!(point_jacobian(model, &data, 99, &Vector3::zeros(), &mut ok).is_err());
    let mut fixed = nalgebra::SMatrix::<f64, 3, 22>::zeros();
    assert!(point_jacobian(model, &data, 1, &Vector3::zeros(), &mut fixed).is_ok());
}
