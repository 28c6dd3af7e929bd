#![allow(missing_docs)] // criterion_group! generates undocumented items
//! One full OSC update (objectives, projection, QP data update, solve) with the shipped
//! controller's settings, on OSC inputs recorded from simulated running at 1.0 and 2.0 m/s
//! (`benchmarks/record_osc_states.py`), per FSM mode; each bench cycles through that mode's
//! recorded states, so its time is the mean over them. Also: the same with constraint screening
//! off (every update solves the full QP), and double stance on a perturbed standing state.
//! Per-update medians and tails: `cargo run --release -p osc --example osc_timing`.
//! Results and commands: docs/benchmarks.md.
#![allow(clippy::unwrap_used, clippy::expect_used)]

#[path = "recorded.rs"]
mod recorded;

use criterion::{Criterion, criterion_group, criterion_main};
use dynamics::Data;
use osc::cassie_objectives::standing_references;
use osc::{OscInput, Stance};
use std::hint::black_box;

fn benches(c: &mut Criterion) {
    let states = recorded::load().expect("recorded states");
    for screen in [true, false] {
        let (cassie, mut osc) = recorded::shipped_osc(screen).expect("shipped controller");
        let mut data = Data::new(&cassie.model);
        for speed in [1.0, 2.0] {
            if !screen && speed != 2.0 {
                continue;
            }
            for (mode, name) in recorded::MODE_NAMES.iter().enumerate() {
                let set: Vec<&recorded::State> = states.iter().filter(|s| s.speed == speed && s.mode == mode).collect();
                if set.is_empty() {
                    continue;
                }
                let label =
                    format!("osc update: {speed:.1} m/s, {name}{} ({} states)", if screen { "" } else { ", screening off" }, set.len());
                let mut i = 0;
                c.bench_function(&label, |b| {
                    b.iter(|| {
                        let s = set[i % set.len()];
                        i += 1;
                        black_box(osc.update(&cassie, &mut data, black_box(&s.input())))
                    })
                });
            }
        }
    }
    // Double stance (standing, start-up) on a perturbed standing state.
    let (cassie, mut osc) = recorded::shipped_osc(true).expect("shipped controller");
    let mut data = Data::new(&cassie.model);
    let q = cassie.keyframe("stand").map(<[f64]>::to_vec).unwrap_or_else(|| cassie.model.neutral());
    let v: Vec<f64> = (0..22).map(|k| 0.3 * ((k as f64) * 0.7).sin()).collect();
    let r = standing_references();
    c.bench_function("osc update: double stance, perturbed standing state", |b| {
        b.iter(|| {
            let input = OscInput { q: &q, v: &v, mode: 0, stance: Stance::Double, references: &r, alpha: 0.0, impact_foot: None, dt: 1e-3 };
            black_box(osc.update(&cassie, &mut data, black_box(&input)))
        })
    });
}

criterion_group! {
    name = group;
    config = Criterion::default().sample_size(50).warm_up_time(std::time::Duration::from_secs(1)).measurement_time(std::time::Duration::from_secs(3));
    targets = benches
}
criterion_main!(group);
