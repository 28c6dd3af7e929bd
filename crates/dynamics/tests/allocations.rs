//! The algorithms never allocate: a counting global allocator around 10,000 calls of each.
#![allow(clippy::unwrap_used, clippy::expect_used)]
mod common;

use dynamics::{
    Data, compute_all_terms, crba, distance_constraints, frame_jacobian, gravity, mass_matrix_inverse, nonlinear_effects, passive_forces,
    point_jacobian, point_jdot_v, rnea,
};
use nalgebra::SMatrix;

#[global_allocator]
static GLOBAL: alloc_counter::CountingAllocator = alloc_counter::CountingAllocator;

#[test]
fn no_algorithm_allocates() {
    let cassie = common::cassie();
    let model = &cassie.model;
    let mut data = Data::new(model);
    let mut rng = common::rng(40);
    let states: Vec<(Vec<f64>, Vec<f64>)> = (0..16).map(|_| common::random_state(model, &mut rng)).collect();
    let a = vec![0.1; model.nv];
    let mut j3 = SMatrix::<f64, 3, 22>::zeros();
    let mut j6 = SMatrix::<f64, 6, 22>::zeros();
    let mut sink = 0.0;
    alloc_counter::reset();
    alloc_counter::arm();
    for i in 0..10_000 {
        let (q, v) = &states[i % states.len()];
        sink += crba(model, &mut data, q).map(|m| m[(0, 0)]).unwrap_or(0.0);
        sink += nonlinear_effects(model, &mut data, q, v).map(|h| h[0]).unwrap_or(0.0);
        sink += gravity(model, &mut data, q).map(|h| h[0]).unwrap_or(0.0);
        sink += rnea(model, &mut data, q, v, &a).map(|h| h[0]).unwrap_or(0.0);
        sink += passive_forces(model, &mut data, q, v).map(|h| h[7]).unwrap_or(0.0);
        if compute_all_terms(model, &mut data, q, v).is_ok() {
            sink += mass_matrix_inverse(model, &mut data).map(|m| m[(0, 0)]).unwrap_or(0.0);
            for side in &cassie.contacts {
                for c in side {
                    let _ = point_jacobian(model, &data, c.body, &c.point, &mut j3);
                    sink += point_jdot_v(model, &data, c.body, &c.point).map(|x| x[0]).unwrap_or(0.0);
                }
            }
            let _ = frame_jacobian(model, &data, 0, &nalgebra::Vector3::zeros(), &mut j6);
            let _ = distance_constraints(model, &mut data);
        }
        sink += j3[(0, 0)] + j6[(0, 0)];
    }
    alloc_counter::disarm();
    let n = alloc_counter::count();
    assert!(sink.is_finite());
    assert_eq!(n, 0, "{n} heap allocations in 10,000 iterations");
}
