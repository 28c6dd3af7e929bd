//! The algorithms never allocate: a counting global allocator around 10,000 calls of each.
#![allow(unsafe_code)] // a global allocator is unsafe by definition
mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use dynamics::{
    Data, compute_all_terms, crba, distance_constraints, frame_jacobian, gravity, nonlinear_effects, passive_forces, point_jacobian,
    point_jdot_v, rnea,
};
use nalgebra::SMatrix;

struct Counting;
static ARMED: AtomicBool = AtomicBool::new(false);
static COUNT: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if ARMED.load(Ordering::Relaxed) {
            COUNT.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        if ARMED.load(Ordering::Relaxed) {
            COUNT.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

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
    COUNT.store(0, Ordering::SeqCst);
    ARMED.store(true, Ordering::SeqCst);
    for i in 0..10_000 {
        let (q, v) = &states[i % states.len()];
        sink += crba(model, &mut data, q).map(|m| m[(0, 0)]).unwrap_or(0.0);
        sink += nonlinear_effects(model, &mut data, q, v).map(|h| h[0]).unwrap_or(0.0);
        sink += gravity(model, &mut data, q).map(|h| h[0]).unwrap_or(0.0);
        sink += rnea(model, &mut data, q, v, &a).map(|h| h[0]).unwrap_or(0.0);
        sink += passive_forces(model, &mut data, q, v).map(|h| h[7]).unwrap_or(0.0);
        if compute_all_terms(model, &mut data, q, v).is_ok() {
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
    ARMED.store(false, Ordering::SeqCst);
    let n = COUNT.load(Ordering::SeqCst);
    assert!(sink.is_finite());
    assert_eq!(n, 0, "{n} heap allocations in 10,000 iterations");
}
