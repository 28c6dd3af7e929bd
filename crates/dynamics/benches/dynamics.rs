#![allow(missing_docs)] // criterion_group! generates undocumented items
//! Criterion benches of the per-tick dynamics work on a recorded-like running state.
//! Results and the command that produced them: docs/benchmarks.md.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use dynamics::{
    Cassie, Data, compute_all_terms, crba, distance_constraints, forward_kinematics_vel, frame_jacobian, mass_matrix_inverse,
    nonlinear_effects, point_jacobian, point_jdot_v,
};
use nalgebra::{SMatrix, Vector3};
use std::hint::black_box;

/// The stand keyframe with a running-like velocity.
fn state(cassie: &Cassie) -> (Vec<f64>, Vec<f64>) {
    let q = cassie.keyframe("stand").map(<[f64]>::to_vec).unwrap_or_else(|| cassie.model.neutral());
    let v: Vec<f64> = (0..cassie.model.nv).map(|k| 0.3 * ((k as f64) * 0.7).sin()).collect();
    (q, v)
}

/// The Jacobian set of one control tick: 4 contact points (J and J̇v), pelvis frame, 2 rods.
fn tick_jacobians(cassie: &Cassie, data: &mut Data, jc: &mut [SMatrix<f64, 3, 22>; 4], jp: &mut SMatrix<f64, 6, 22>) -> f64 {
    let model = &cassie.model;
    let mut s = 0.0;
    for (k, c) in cassie.contacts.iter().flatten().enumerate() {
        let _ = point_jacobian(model, data, c.body, &c.point, &mut jc[k]);
        s += point_jdot_v(model, data, c.body, &c.point).map(|a| a[2]).unwrap_or(0.0);
    }
    let _ = frame_jacobian(model, data, 0, &Vector3::zeros(), jp);
    let _ = distance_constraints(model, data);
    s
}

fn benches(c: &mut Criterion) {
    let cassie = Cassie::shipped().expect("shipped model");
    let model = &cassie.model;
    let mut data = Data::new(model);
    let (q, v) = state(&cassie);
    let mut jc = [SMatrix::<f64, 3, 22>::zeros(); 4];
    let mut jp = SMatrix::<f64, 6, 22>::zeros();

    c.bench_function("mass_matrix (crba, incl. kinematics)", |b| {
        b.iter(|| black_box(crba(model, &mut data, black_box(&q)).map(|m| m[(0, 0)])))
    });
    c.bench_function("bias (rnea h(q,v), incl. kinematics)", |b| {
        b.iter(|| black_box(nonlinear_effects(model, &mut data, black_box(&q), black_box(&v)).map(|h| h[0])))
    });
    c.bench_function("jacobian set (4 contacts J+Jdv, pelvis, 2 rods)", |b| {
        let _ = forward_kinematics_vel(model, &mut data, &q, &v);
        b.iter(|| black_box(tick_jacobians(&cassie, &mut data, &mut jc, &mut jp)))
    });
    c.bench_function("tick: compute_all_terms + jacobian set", |b| {
        b.iter(|| {
            let _ = compute_all_terms(model, &mut data, black_box(&q), black_box(&v));
            black_box(tick_jacobians(&cassie, &mut data, &mut jc, &mut jp))
        })
    });
    let _ = crba(model, &mut data, &q);
    c.bench_function("mass_matrix_inverse (tree-sparse LTL, M given)", |b| {
        b.iter(|| black_box(mass_matrix_inverse(model, black_box(&mut data)).map(|m| m[(0, 0)])))
    });
    let m = nalgebra::SMatrix::<f64, 22, 22>::from_iterator(data.mass_matrix.iter().copied());
    c.bench_function("mass matrix inverse, dense (nalgebra Cholesky, for comparison)", |b| {
        b.iter(|| black_box(nalgebra::Cholesky::new(black_box(m)).map(|c| c.inverse()[(0, 0)])))
    });
}

criterion_group! {
    name = group;
    config = Criterion::default().sample_size(200).measurement_time(std::time::Duration::from_secs(3));
    targets = benches
}
criterion_main!(group);
