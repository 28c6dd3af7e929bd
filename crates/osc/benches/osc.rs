#![allow(missing_docs)] // criterion_group! generates undocumented items
//! One full OSC update (objectives, projection, QP data update, solve) per contact mode, on a
//! perturbed standing state. Results and command: docs/benchmarks.md.

use criterion::{Criterion, criterion_group, criterion_main};
use dynamics::{Cassie, Data};
use osc::cassie_objectives::{running_objectives, standing_references};
use osc::{Osc, OscInput, OscSettings, Stance};
use std::hint::black_box;

fn state(cassie: &Cassie) -> (Vec<f64>, Vec<f64>) {
    let q = cassie.keyframe("stand").map(<[f64]>::to_vec).unwrap_or_else(|| cassie.model.neutral());
    let v: Vec<f64> = (0..22).map(|k| 0.3 * ((k as f64) * 0.7).sin()).collect();
    (q, v)
}

fn benches(c: &mut Criterion) {
    let cassie = Cassie::shipped().expect("shipped model");
    let objectives = running_objectives(&cassie).expect("objectives");
    let mut osc = Osc::new(&cassie, OscSettings::default(), objectives).expect("osc");
    let mut data = Data::new(&cassie.model);
    let (q, v) = state(&cassie);
    let r = standing_references();
    for (name, mode, stance, alpha) in [
        ("osc update: left stance, projection on", 0, Stance::Left, 1.0),
        ("osc update: left stance, projection off", 0, Stance::Left, 0.0),
        ("osc update: flight, projection on", 1, Stance::Flight, 1.0),
        ("osc update: double stance", 0, Stance::Double, 0.0),
    ] {
        c.bench_function(name, |b| {
            b.iter(|| {
                let input = OscInput { q: &q, v: &v, mode, stance, references: &r, alpha, impact_foot: Some(0), dt: 1e-3 };
                black_box(osc.update(&cassie, &mut data, black_box(&input)))
            })
        });
    }
}

criterion_group! {
    name = group;
    config = Criterion::default().sample_size(100).measurement_time(std::time::Duration::from_secs(3));
    targets = benches
}
criterion_main!(group);
