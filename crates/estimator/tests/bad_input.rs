//! Test 4: every rejected input returns its status and leaves the state bit-identical.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::fingerprint;
use estimator::{ContactMeasurement, DtFault, EkfSettings, EkfStatus, Iekf, ImuFault, MeasurementFault, PoseFault};
use nalgebra::{Matrix3, Vector3};

fn running_filter() -> Iekf {
    let mut ekf = Iekf::new(EkfSettings::default()).unwrap();
    let feet = [good(0.13), good(-0.13)];
    for _ in 0..10 {
        assert_eq!(ekf.propagate(&Vector3::new(0.1, 0.0, 0.0), &Vector3::new(0.0, 0.0, 9.8), 0.0005), EkfStatus::Ok);
        assert_eq!(ekf.correct(&feet), EkfStatus::Ok);
    }
    ekf
}

fn good(y: f64) -> ContactMeasurement {
    ContactMeasurement { in_contact: true, p_rel: Vector3::new(0.05, y, -0.9), cov: Matrix3::identity() * 1e-6 }
}

#[test]
fn rejected_imu_and_dt_leave_state_bit_identical() {
    let mut ekf = running_filter();
    let before = fingerprint(&ekf);
    let w = Vector3::new(0.1, 0.2, 0.3);
    let a = Vector3::new(0.0, 0.0, 9.81);
    let nan = Vector3::new(f64::NAN, 0.0, 0.0);
    let inf = Vector3::new(0.0, f64::INFINITY, 0.0);
    let cases = [
        (w, a, f64::NAN, EkfStatus::RejectedDt(DtFault::NonFinite)),
        (w, a, f64::INFINITY, EkfStatus::RejectedDt(DtFault::NonFinite)),
        (w, a, 0.0, EkfStatus::RejectedDt(DtFault::NonPositive)),
        (w, a, -1e-3, EkfStatus::RejectedDt(DtFault::NonPositive)),
        (w, a, 0.0051, EkfStatus::RejectedDt(DtFault::TooLarge)),
        (nan, a, 5e-4, EkfStatus::RejectedImu(ImuFault::NonFiniteGyro)),
        (inf, a, 5e-4, EkfStatus::RejectedImu(ImuFault::NonFiniteGyro)),
        (w, nan, 5e-4, EkfStatus::RejectedImu(ImuFault::NonFiniteAccel)),
        (w, -inf, 5e-4, EkfStatus::RejectedImu(ImuFault::NonFiniteAccel)),
        (Vector3::new(36.0, 0.0, 0.0), a, 5e-4, EkfStatus::RejectedImu(ImuFault::GyroOutOfRange)),
        (w, Vector3::new(0.0, 100.0, 130.0), 5e-4, EkfStatus::RejectedImu(ImuFault::AccelOutOfRange)),
    ];
    for (gyro, accel, dt, expected) in cases {
        assert_eq!(ekf.propagate(&gyro, &accel, dt), expected);
        assert_eq!(fingerprint(&ekf), before, "{expected:?} changed the state");
    }
    assert_eq!(ekf.propagate(&w, &a, 5e-4), EkfStatus::Ok);
    assert_ne!(fingerprint(&ekf), before);
}

#[test]
fn rejected_measurements_leave_state_bit_identical() {
    let mut ekf = running_filter();
    let before = fingerprint(&ekf);
    let mut nan_pos = good(0.13);
    nan_pos.p_rel.x = f64::NAN;
    let mut far = good(-0.13);
    far.p_rel = Vector3::new(0.0, 0.0, -1.6);
    let mut nan_cov = good(0.13);
    nan_cov.cov[(1, 2)] = f64::NAN;
    let mut neg = good(-0.13);
    neg.cov[(2, 2)] = -1e-6;
    let cases = [
        ([nan_pos, good(-0.13)], MeasurementFault::NonFinitePosition(0)),
        ([good(0.13), far], MeasurementFault::OutOfRange(1)),
        ([nan_cov, good(-0.13)], MeasurementFault::NonFiniteCovariance(0)),
        ([good(0.13), neg], MeasurementFault::NegativeVariance(1)),
    ];
    for (feet, fault) in cases {
        assert_eq!(ekf.correct(&feet), EkfStatus::RejectedMeasurement(fault));
        assert_eq!(fingerprint(&ekf), before, "{fault:?} changed the state");
    }
    // A NaN in a foot that is NOT in contact is ignored (that foot lifts off normally).
    let mut off = nan_pos;
    off.in_contact = false;
    assert_eq!(ekf.correct(&[off, good(-0.13)]), EkfStatus::Ok);
    assert_eq!(ekf.contact_flags(), [false, true]);
    assert!(ekf.state().is_finite() && ekf.covariance().iter().all(|x| x.is_finite()));
}

#[test]
fn rejected_reset_leaves_state_bit_identical() {
    let mut ekf = running_filter();
    let before = fingerprint(&ekf);
    let (p, v) = (Vector3::new(0.0, 0.0, 1.0), Vector3::zeros());
    assert_eq!(ekf.reset([1.0, 0.1, 0.0, 0.0], p, v), EkfStatus::RejectedPose(PoseFault::NonUnitQuaternion));
    assert_eq!(ekf.reset([0.0; 4], p, v), EkfStatus::RejectedPose(PoseFault::NonUnitQuaternion));
    assert_eq!(ekf.reset([f64::NAN, 0.0, 0.0, 0.0], p, v), EkfStatus::RejectedPose(PoseFault::NonFinite));
    assert_eq!(ekf.reset([1.0, 0.0, 0.0, 0.0], Vector3::new(f64::NAN, 0.0, 0.0), v), EkfStatus::RejectedPose(PoseFault::NonFinite));
    assert_eq!(fingerprint(&ekf), before);
    let h = 0.5f64.sqrt();
    assert_eq!(ekf.reset([h, 0.0, 0.0, h], p, v), EkfStatus::Ok);
    assert_eq!(ekf.state().position, p);
    assert_eq!(ekf.contact_flags(), [false, false]);
    assert_eq!(ekf.covariance(), ekf.initial_covariance());
}

/// Long random abuse: a mix of valid and invalid inputs never puts a NaN in the state.
#[test]
fn no_nan_enters_the_state() {
    let mut ekf = running_filter();
    let specials = [f64::NAN, f64::INFINITY, -f64::INFINITY, 1e300, -0.0, 0.0];
    for k in 0..5000usize {
        let sp = specials[k % specials.len()];
        let w = if k % 7 == 0 { Vector3::new(sp, 0.0, 0.0) } else { Vector3::new(0.1, -0.2, 0.05) };
        let a = if k % 11 == 0 { Vector3::new(0.0, sp, 9.8) } else { Vector3::new(0.0, 0.0, 9.8) };
        let dt = if k % 13 == 0 { sp } else { 5e-4 };
        let _ = ekf.propagate(&w, &a, dt);
        let mut f0 = good(0.13);
        if k % 5 == 0 {
            f0.p_rel.z = sp;
        }
        let f1 = if k % 300 < 150 { good(-0.13) } else { ContactMeasurement::NONE };
        let _ = ekf.correct(&[f0, f1]);
        assert!(ekf.state().is_finite() && ekf.covariance().iter().all(|x| x.is_finite()), "step {k}");
    }
}
