//! Bias forces and gravity: physical identities (energy, potential, power) and RNEA = M a + h.
#![allow(clippy::unwrap_used, clippy::expect_used)]
mod common;

use dynamics::{Data, center_of_mass, crba, gravity, kinetic_energy, nonlinear_effects, rnea};
use nalgebra::DVector;

#[test]
fn kinetic_energy_equals_half_v_m_v() {
    let cassie = common::cassie();
    let model = &cassie.model;
    let mut bare = model.clone();
    for d in bare.dof.iter_mut() {
        d.armature = 0.0;
    }
    let mut data = Data::new(model);
    let mut rng = common::rng(20);
    for _ in 0..100 {
        let (q, v) = common::random_state(model, &mut rng);
        let m = crba(&bare, &mut data, &q).unwrap().clone();
        let vv = DVector::from_column_slice(&v);
        let e_m = 0.5 * vv.dot(&(&m * &vv));
        let e_tw = kinetic_energy(model, &mut data, &q, &v).unwrap();
        assert!((e_m - e_tw).abs() < 1e-11 * (1.0 + e_tw), "{e_m} vs {e_tw}");
    }
}

#[test]
fn gravity_is_the_gradient_of_potential_energy() {
    let cassie = common::cassie();
    let model = &cassie.model;
    let mut data = Data::new(model);
    let mut rng = common::rng(21);
    let h = 1e-6;
    for _ in 0..50 {
        let (q, v) = common::random_state(model, &mut rng);
        let g = gravity(model, &mut data, &q).unwrap().clone();
        // V(q) = −m gᵀ c(q); dV/dt along v is gᵀ(q) v.
        let pot = |data: &mut Data, q: &[f64]| -model.total_mass() * model.gravity.dot(&center_of_mass(model, data, q).unwrap());
        let dv = (pot(&mut data, &common::step(model, &q, &v, h)) - pot(&mut data, &common::step(model, &q, &v, -h))) / (2.0 * h);
        let an = g.dot(&DVector::from_column_slice(&v));
        assert!((dv - an).abs() < 1e-6 * (1.0 + an.abs()), "{dv} vs {an}");
    }
}

#[test]
fn coriolis_power_equals_half_v_mdot_v() {
    // vᵀ C(q, v) v = ½ vᵀ Ṁ v (skew symmetry of Ṁ − 2C): a fact independent of RNEA's recursion.
    let cassie = common::cassie();
    let model = &cassie.model;
    let mut data = Data::new(model);
    let mut rng = common::rng(22);
    let h = 1e-6;
    for _ in 0..50 {
        let (q, v) = common::random_state(model, &mut rng);
        let vv = DVector::from_column_slice(&v);
        let c_v = nonlinear_effects(model, &mut data, &q, &v).unwrap().clone() - gravity(model, &mut data, &q).unwrap().clone();
        let mp = crba(model, &mut data, &common::step(model, &q, &v, h)).unwrap().clone();
        let mm = crba(model, &mut data, &common::step(model, &q, &v, -h)).unwrap().clone();
        let mdot = (mp - mm) / (2.0 * h);
        let lhs = vv.dot(&c_v);
        let rhs = 0.5 * vv.dot(&(&mdot * &vv));
        assert!((lhs - rhs).abs() < 1e-5 * (1.0 + rhs.abs()), "{lhs} vs {rhs}");
    }
}

#[test]
fn rnea_equals_mass_matrix_times_acceleration_plus_bias() {
    let cassie = common::cassie();
    let model = &cassie.model;
    let mut data = Data::new(model);
    let mut rng = common::rng(23);
    for _ in 0..100 {
        let (q, v) = common::random_state(model, &mut rng);
        let a = common::random_vector(model.nv, &mut rng);
        let m = crba(model, &mut data, &q).unwrap().clone();
        let hh = nonlinear_effects(model, &mut data, &q, &v).unwrap().clone();
        let tau = rnea(model, &mut data, &q, &v, &a).unwrap().clone();
        let av = DVector::from_column_slice(&a);
        let arm = DVector::from_iterator(model.nv, (0..model.nv).map(|k| model.dof[k].armature * a[k]));
        let expected = &m * &av - arm + hh;
        assert!((tau - &expected).amax() < 1e-10 * (1.0 + expected.amax()));
    }
}

#[test]
fn standing_robot_gravity_on_the_base_is_its_weight() {
    let cassie = common::cassie();
    let model = &cassie.model;
    let mut data = Data::new(model);
    let q = cassie.keyframe("stand").unwrap();
    let g = gravity(model, &mut data, q).unwrap();
    // M v̇ + g = τ: holding the robot still takes an upward force m·9.81 on the base.
    assert!((g[2] - model.total_mass() * 9.81).abs() < 1e-10);
    assert!(g[0].abs() < 1e-12 && g[1].abs() < 1e-12);
}
