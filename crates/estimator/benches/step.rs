//! Bench of the full 2 kHz tick: `StateEstimator::step` (leg kinematics of both legs through
//! `dynamics`, contact detection, propagate, stacked correction with both feet) and
//! `LegKinematics::update` alone. Results: see `crates/estimator/BENCHMARKS.md`
//! (2026-12-13, estimator 0.1.0, Intel(R) Xeon(R) Processor, 2 cores, loaded: step 7.78 µs, legs 0.52 µs median).
#![allow(missing_docs)] // criterion_group! generates undocumented items
#![allow(clippy::expect_used)] // fixture setup

use criterion::{Criterion, criterion_group, criterion_main};
use estimator::{EstimatorSettings, EstimatorStatus, LegKinematics, SensorSample, StateEstimator};
use nalgebra::Vector3;
use std::hint::black_box;

fn benches(c: &mut Criterion) {
    let cassie = dynamics::Cassie::shipped().expect("shipped model builds");
    let mut q = [0.0; 23];
    q.copy_from_slice(cassie.keyframe("stand").expect("stand keyframe"));
    let mut joints = [0.0; 16];
    joints.copy_from_slice(&q[7..]);
    for f in 0..2 {
        joints[cassie.knee_spring_v[f] - 6] = -0.03;
        joints[cassie.heel_spring_v[f] - 6] = -0.03;
    }
    let mut est = StateEstimator::new(&cassie, EstimatorSettings::default()).expect("default settings are valid");
    let _ = est.reset(&q, &[0.0; 22]);
    let mut s = SensorSample {
        t: 0.0,
        gyro: Vector3::new(0.01, -0.02, 0.03),
        accel: Vector3::new(0.1, -0.05, 9.81),
        joint_position: joints,
        joint_velocity: [0.0; 16],
    };
    let _ = est.step(&s, None);
    s.t += 0.0005;
    assert_eq!(est.step(&s, None).status, EstimatorStatus::Ok);
    assert_eq!(est.output().contacts, [true, true]);
    c.bench_function("state_estimator_step_2_contacts", |b| {
        b.iter(|| {
            s.t += 0.0005;
            black_box(est.step(black_box(&s), None).status)
        })
    });
    let mut legs = LegKinematics::new(&cassie, 0.017).expect("valid noise");
    c.bench_function("leg_kinematics_update", |b| b.iter(|| black_box(legs.update(black_box(&joints)).map(|f| f[0].p_rel.z).ok())));
}

criterion_group!(step_benches, benches);
criterion_main!(step_benches);
