//! Achilles-rod closures: residual at the stand keyframe, J_h and J̇_h v by finite differences.
#![allow(clippy::unwrap_used, clippy::expect_used)]
mod common;

use dynamics::{Data, distance_constraints, forward_kinematics, forward_kinematics_vel};
use nalgebra::DVector;

fn residual(model: &dynamics::Model, data: &mut Data, q: &[f64]) -> DVector<f64> {
    forward_kinematics(model, data, q).unwrap();
    distance_constraints(model, data).unwrap();
    data.constraint_residual.clone()
}

fn jv(model: &dynamics::Model, data: &mut Data, q: &[f64], v: &[f64]) -> DVector<f64> {
    forward_kinematics(model, data, q).unwrap();
    distance_constraints(model, data).unwrap();
    &data.constraint_jacobian * DVector::from_column_slice(v)
}

#[test]
fn stand_keyframe_closes_both_rods() {
    let cassie = common::cassie();
    let mut data = Data::new(&cassie.model);
    let phi = residual(&cassie.model, &mut data, cassie.keyframe("stand").unwrap());
    assert_eq!(phi.len(), 2);
    assert!(phi.amax() < 1e-12, "{phi}");
}

#[test]
fn rod_jacobian_and_jdot_v_match_finite_differences() {
    let cassie = common::cassie();
    let model = &cassie.model;
    let mut data = Data::new(model);
    let mut rng = common::rng(30);
    let h = 1e-6;
    for _ in 0..100 {
        let (q, v) = common::random_state(model, &mut rng);
        let fd = (residual(model, &mut data, &common::step(model, &q, &v, h))
            - residual(model, &mut data, &common::step(model, &q, &v, -h)))
            / (2.0 * h);
        let an = jv(model, &mut data, &q, &v);
        assert!((&fd - &an).amax() < 1e-7, "J_h v {an} vs {fd}");
        let fd2 = (jv(model, &mut data, &common::step(model, &q, &v, h), &v) - jv(model, &mut data, &common::step(model, &q, &v, -h), &v))
            / (2.0 * h);
        forward_kinematics_vel(model, &mut data, &q, &v).unwrap();
        distance_constraints(model, &mut data).unwrap();
        let an2 = data.constraint_jdot_v.clone();
        assert!((&fd2 - &an2).amax() < 1e-6 * (1.0 + an2.amax()), "J̇_h v {an2} vs {fd2}");
    }
}

#[test]
fn rod_jacobian_depends_only_on_leg_joints() {
    let cassie = common::cassie();
    let model = &cassie.model;
    let mut data = Data::new(model);
    let (q, _) = common::random_state(model, &mut common::rng(31));
    forward_kinematics(model, &mut data, &q).unwrap();
    distance_constraints(model, &mut data).unwrap();
    let j = &data.constraint_jacobian;
    // A distance between two points of one leg does not change with base motion or the other leg.
    for c in 0..6 {
        assert!(j[(0, c)].abs() < 1e-12 && j[(1, c)].abs() < 1e-12);
    }
    for c in 14..22 {
        assert!(j[(0, c)].abs() < 1e-12);
    }
    for c in 6..14 {
        assert!(j[(1, c)].abs() < 1e-12);
    }
}
