//! Shared fixtures: the shipped Cassie model and random states.
#![allow(dead_code)]

use dynamics::{Cassie, Model};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub fn cassie() -> Cassie {
    Cassie::shipped().expect("shipped Cassie model builds")
}

pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// A random state: joint angles inside their limits, a random base pose and velocities.
pub fn random_state(model: &Model, rng: &mut ChaCha8Rng) -> (Vec<f64>, Vec<f64>) {
    let mut q = vec![0.0; model.nq];
    for k in 0..3 {
        q[k] = rng.random_range(-2.0..2.0);
    }
    q[2] += 1.0;
    let mut quat = [0.0; 4];
    for x in quat.iter_mut() {
        *x = rng.random_range(-1.0..1.0);
    }
    let n = quat.iter().map(|x| x * x).sum::<f64>().sqrt();
    for k in 0..4 {
        q[3 + k] = quat[k] / n;
    }
    for (j, b) in model.bodies[1..].iter().enumerate() {
        let (lo, hi) = (model.lower_limit[j], model.upper_limit[j]);
        let (lo, hi) = if lo.is_finite() && hi.is_finite() && hi > lo { (lo, hi) } else { (-1.0, 1.0) };
        q[b.idx_q] = rng.random_range(lo..hi);
    }
    let v = (0..model.nv).map(|_| rng.random_range(-2.0..2.0)).collect();
    (q, v)
}

pub fn random_vector(n: usize, rng: &mut ChaCha8Rng) -> Vec<f64> {
    (0..n).map(|_| rng.random_range(-1.0..1.0)).collect()
}

/// q ⊕ (v·dt).
pub fn step(model: &Model, q: &[f64], v: &[f64], dt: f64) -> Vec<f64> {
    let mut out = vec![0.0; model.nq];
    dynamics::integrate(model, q, v, dt, &mut out).expect("valid state");
    out
}

pub fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}
