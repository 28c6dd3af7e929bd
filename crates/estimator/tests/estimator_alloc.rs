//! Zero heap allocations in 10 000 `StateEstimator::step` calls (leg kinematics through
//! `dynamics`, contact detection with touchdowns and liftoffs, propagation and correction).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use estimator::{EstimatorSettings, EstimatorStatus, SensorSample, StateEstimator};
use nalgebra::Vector3;

#[global_allocator]
static GLOBAL: alloc_counter::CountingAllocator = alloc_counter::CountingAllocator;

#[test]
fn ten_thousand_steps_allocate_nothing() {
    let cassie = dynamics::Cassie::shipped().unwrap();
    let mut est = StateEstimator::new(&cassie, EstimatorSettings::default()).unwrap();
    let mut q = [0.0; 23];
    q.copy_from_slice(cassie.keyframe("stand").unwrap());
    let mut joints = [0.0; 16];
    joints.copy_from_slice(&q[7..]);
    let (knee, heel) = (cassie.knee_spring_v.map(|v| v - 6), cassie.heel_spring_v.map(|v| v - 6));
    let mut ok = 0usize;
    let mut changes = 0usize;
    let mut last = [false; 2];
    alloc_counter::reset();
    alloc_counter::arm();
    assert_eq!(est.reset(&q, &[0.0; 22]), EstimatorStatus::Initialized);
    for k in 0..10_000usize {
        let t = k as f64 * 5e-4;
        let phase = k % 600;
        let on = [phase < 330, !(30..270).contains(&phase)];
        let mut j = joints;
        for f in 0..2 {
            j[knee[f]] = if on[f] { -0.03 } else { 0.0 };
            j[heel[f]] = -0.02;
        }
        j[2] += 0.01 * (t * 3.0).sin();
        let s = SensorSample {
            t,
            gyro: Vector3::new(0.02 * t.sin(), 0.01, -0.005),
            accel: Vector3::new(0.1, 0.0, 9.81),
            joint_position: j,
            joint_velocity: [0.0; 16],
        };
        let out = est.step(&s, Some(on));
        ok += (out.status == EstimatorStatus::Ok) as usize;
        changes += (out.contacts != last) as usize;
        last = out.contacts;
        let _ = est.covariance();
        let _ = out.status.as_str();
    }
    alloc_counter::disarm();
    assert_eq!(alloc_counter::count(), 0, "allocations on the hot path");
    assert_eq!(ok, 9_999);
    assert!(changes > 50, "touchdowns and liftoffs happened: {changes}");
}
