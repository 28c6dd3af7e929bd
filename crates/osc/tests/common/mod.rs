//! Shared fixtures: the shipped model, the authors' objectives, random running-like states.
#![allow(dead_code)]

use dynamics::{Cassie, Data};
use nalgebra::{UnitQuaternion, Vector3};
use osc::cassie_objectives::running_objectives;
use osc::{Osc, OscInput, OscSettings, Reference, Stance};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub fn cassie() -> Cassie {
    Cassie::shipped().expect("shipped model")
}

pub fn osc(cassie: &Cassie, settings: OscSettings) -> Osc {
    Osc::new(cassie, settings, running_objectives(cassie).expect("objectives")).expect("osc")
}

/// A perturbation of the stand keyframe: small joint offsets, a tilt, random velocities.
pub fn random_state(cassie: &Cassie, rng: &mut ChaCha8Rng) -> (Vec<f64>, Vec<f64>) {
    let mut q = cassie.keyframe("stand").expect("stand").to_vec();
    for k in 7..23 {
        q[k] += rng.random_range(-0.1..0.1);
    }
    let tilt = UnitQuaternion::from_euler_angles(rng.random_range(-0.1..0.1), rng.random_range(-0.1..0.1), rng.random_range(-3.0..3.0));
    q[3] = tilt.w;
    q[4] = tilt.i;
    q[5] = tilt.j;
    q[6] = tilt.k;
    let v = (0..22).map(|_| rng.random_range(-0.5..0.5)).collect();
    (q, v)
}

/// References near the current outputs, so the QP has a meaningful but feasible task.
pub fn references(rng: &mut ChaCha8Rng) -> Vec<Reference> {
    let mut refs = osc::cassie_objectives::standing_references();
    for r in refs.iter_mut() {
        r.ydot = Vector3::new(rng.random_range(-0.2..0.2), rng.random_range(-0.2..0.2), rng.random_range(-0.2..0.2));
    }
    refs
}

pub const MODES: [(usize, Stance); 4] = [(0, Stance::Left), (1, Stance::Flight), (2, Stance::Right), (3, Stance::Flight)];

pub fn input<'a>(
    q: &'a [f64],
    v: &'a [f64],
    refs: &'a [Reference],
    mode: usize,
    stance: Stance,
    alpha: f64,
    impact_foot: Option<usize>,
) -> OscInput<'a> {
    OscInput { q, v, mode, stance, references: refs, alpha, impact_foot, dt: 1e-3 }
}

pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

pub fn data(cassie: &Cassie) -> Data {
    Data::new(&cassie.model)
}
