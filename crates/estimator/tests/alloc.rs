//! Test 5: zero heap allocations in 10 000 propagate + correct calls with touchdowns and liftoffs.
//! A counting global allocator (the only test in this binary, so no other test allocates).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use estimator::{ContactDetector, ContactMeasurement, ContactSettings, EkfSettings, EkfStatus, Iekf};
use nalgebra::{Matrix3, Vector3};

#[global_allocator]
static GLOBAL: alloc_counter::CountingAllocator = alloc_counter::CountingAllocator;

#[test]
fn ten_thousand_ticks_allocate_nothing() {
    let mut ekf = Iekf::new(EkfSettings::default()).unwrap();
    let mut detector = ContactDetector::new(ContactSettings::default()).unwrap();
    let cov = Matrix3::identity() * 1e-5;
    let mut ok = 0usize;
    let mut changes = 0usize;
    let mut last = [false; 2];
    // The counter works: one armed Vec allocation is seen.
    alloc_counter::arm();
    let probe = std::hint::black_box(vec![1u8; 16]);
    alloc_counter::disarm();
    assert_eq!(alloc_counter::take(), 1);
    drop(probe);
    alloc_counter::arm();
    for k in 0..10_000usize {
        let t = k as f64 * 5e-4;
        let w = Vector3::new(0.2 * t.sin(), 0.1, -0.05);
        let a = Vector3::new(0.1, 0.0, 9.81);
        // Alternate stance: left on for 300 ticks, right on for 300 ticks, with double support.
        let phase = k % 600;
        let knee = [if phase < 330 { -0.03 } else { 0.0 }, if !(30..270).contains(&phase) { -0.03 } else { 0.0 }];
        let flags = detector.update(knee, [-0.02, -0.02], [true, true]);
        let feet = [0, 1].map(|i| ContactMeasurement {
            in_contact: flags[i],
            p_rel: Vector3::new(0.05, if i == 0 { 0.13 } else { -0.13 }, -0.9),
            cov,
        });
        ok += (ekf.propagate(&w, &a, 5e-4) == EkfStatus::Ok) as usize;
        ok += (ekf.correct(&feet) == EkfStatus::Ok) as usize;
        let _ = ekf.output();
        changes += (ekf.contact_flags() != last) as usize;
        last = ekf.contact_flags();
    }
    alloc_counter::disarm();
    assert_eq!(alloc_counter::count(), 0, "allocations on the hot path");
    assert_eq!(ok, 20_000);
    assert!(changes > 50, "touchdowns and liftoffs happened: {changes}");
}
