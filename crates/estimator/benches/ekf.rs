//! Hot-path benches: one propagate, and one propagate + correct with both feet in contact.
//! Results: see `crates/estimator/BENCHMARKS.md`
//! (2026-12-13, estimator 0.1.0, Intel(R) Xeon(R) Processor, 2 cores: propagate 2.94 µs, propagate + correct 6.79 µs median).
#![allow(missing_docs)] // criterion_group! generates undocumented items
#![allow(clippy::expect_used)] // fixture setup

use criterion::{Criterion, criterion_group, criterion_main};
use estimator::{ContactMeasurement, EkfSettings, EkfStatus, Iekf};
use nalgebra::{Matrix3, Vector3};
use std::hint::black_box;

fn fixture() -> (Iekf, [ContactMeasurement; 2]) {
    let mut ekf = Iekf::new(EkfSettings::default()).expect("default settings are valid");
    let cov = Matrix3::identity() * 1e-5;
    let feet = [
        ContactMeasurement { in_contact: true, p_rel: Vector3::new(0.05, 0.13, -0.9), cov },
        ContactMeasurement { in_contact: true, p_rel: Vector3::new(0.05, -0.13, -0.9), cov },
    ];
    assert_eq!(ekf.correct(&feet), EkfStatus::Ok);
    assert_eq!(ekf.contact_flags(), [true, true]);
    (ekf, feet)
}

fn benches(c: &mut Criterion) {
    let gyro = Vector3::new(0.01, -0.02, 0.03);
    let accel = Vector3::new(0.1, -0.05, 9.81);
    let dt = 0.0005;
    let (mut ekf, feet) = fixture();
    c.bench_function("propagate", |b| b.iter(|| black_box(ekf.propagate(black_box(&gyro), black_box(&accel), black_box(dt)))));
    let (mut ekf, feet2) = (fixture().0, feet);
    c.bench_function("propagate_correct_2_contacts", |b| {
        b.iter(|| {
            let s1 = ekf.propagate(black_box(&gyro), black_box(&accel), black_box(dt));
            let s2 = ekf.correct(black_box(&feet2));
            black_box((s1, s2))
        })
    });
}

criterion_group!(ekf_benches, benches);
criterion_main!(ekf_benches);
