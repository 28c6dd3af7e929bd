//! Settings: defaults, validation, TOML loading; the contact detector; the pelvis output.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use estimator::{ContactDetector, ContactFusion, ContactSettings, EkfSettings, EkfStatus, EstimatorError, Iekf, PelvisState};
use nalgebra::{UnitQuaternion, Vector3};

#[test]
fn defaults_are_the_authors_values_and_valid() {
    let s = EkfSettings::default();
    assert!(s.validate().is_ok());
    assert_eq!((s.gyro_noise_std, s.accel_noise_std, s.contact_noise_std), (0.002, 0.04, 0.05));
    assert_eq!((s.p0_rotation, s.p0_velocity, s.p0_accel_bias), (1e-4, 1e-2, 1e-2));
    assert_eq!((s.contact.knee_threshold, s.contact.heel_threshold), (-0.015, -0.01));
    assert_eq!(s.imu_position_in_pelvis, [0.03155, 0.0, -0.07996]);
}

#[test]
fn loads_from_toml_table() {
    let text = r#"
        gyro_noise_std = 0.003
        max_dt = 0.002
        gravity = [0.0, 0.0, -9.80665]
        [contact]
        release_margin = 0.002
        min_dwell_ticks = 4
        fusion = "sensed_and_expected"
    "#;
    let s = EkfSettings::from_toml_str(text).unwrap();
    assert_eq!(s.gyro_noise_std, 0.003);
    assert_eq!(s.max_dt, 0.002);
    assert_eq!(s.gravity[2], -9.80665);
    assert_eq!(s.accel_noise_std, 0.04, "missing fields take defaults");
    assert_eq!(s.contact.fusion, ContactFusion::SensedAndExpected);
    assert_eq!(s.contact.min_dwell_ticks, 4);
    assert!(matches!(EkfSettings::from_toml_str("max_dt = -1.0"), Err(EstimatorError::InvalidSetting { field: "max_dt", .. })));
    assert!(matches!(EkfSettings::from_toml_str("no_such_field = 1"), Err(EstimatorError::Toml(_))));
    let bad = EkfSettings { imu_rotation_in_pelvis: [1.0, 1.0, 0.0, 0.0], ..EkfSettings::default() };
    assert!(Iekf::new(bad).is_err());
}

#[test]
fn contact_detector_and_or_hysteresis_dwell() {
    let mut d = ContactDetector::new(ContactSettings::default()).unwrap();
    assert_eq!(d.update([-0.02, -0.02], [-0.005, -0.02], [false; 2]), [false, true], "AND of knee and heel");
    assert_eq!(d.update([-0.014, -0.02], [-0.02, -0.009], [false; 2]), [false, false]);
    let hyst = ContactSettings { release_margin: 0.003, ..ContactSettings::default() };
    let mut d = ContactDetector::new(hyst).unwrap();
    assert_eq!(d.update([-0.02; 2], [-0.02; 2], [false; 2]), [true, true]);
    assert_eq!(d.update([-0.013, -0.011], [-0.02; 2], [false; 2]), [true, false], "released above threshold + margin");
    assert_eq!(d.update([-0.014, -0.014], [-0.02; 2], [false; 2]), [true, false], "re-engage needs below threshold");
    let dwell = ContactSettings { min_dwell_ticks: 3, ..ContactSettings::default() };
    let mut d = ContactDetector::new(dwell).unwrap();
    let on = ([-0.02; 2], [-0.02; 2]);
    let off = ([0.0; 2], [0.0; 2]);
    assert_eq!(d.update(on.0, on.1, [false; 2]), [true, true]);
    assert_eq!(d.update(off.0, off.1, [false; 2]), [true, true], "held for the dwell");
    assert_eq!(d.update(off.0, off.1, [false; 2]), [true, true]);
    assert_eq!(d.update(off.0, off.1, [false; 2]), [false, false]);
    // Sensed [true, false], expected [false, true].
    for (fusion, expect) in [
        (ContactFusion::SensedOnly, [true, false]),
        (ContactFusion::SensedAndExpected, [false, false]),
        (ContactFusion::SensedOrExpected, [true, true]),
    ] {
        let mut d = ContactDetector::new(ContactSettings { fusion, ..ContactSettings::default() }).unwrap();
        assert_eq!(d.update([-0.02, 0.0], [-0.02, 0.0], [false, true]), expect, "{fusion:?}");
        assert_eq!(d.sensed(), [true, false]);
    }
}

#[test]
fn pelvis_output_round_trips_and_uses_lever_arm() {
    let s = EkfSettings {
        imu_rotation_in_pelvis: {
            let q = UnitQuaternion::from_euler_angles(0.0, 0.1, 0.0);
            let c = q.quaternion();
            [c.w, c.i, c.j, c.k]
        },
        ..EkfSettings::default()
    };
    let mut ekf = Iekf::new(s).unwrap();
    let pelvis = PelvisState {
        position: Vector3::new(1.0, 2.0, 0.9),
        orientation: UnitQuaternion::from_euler_angles(0.1, -0.2, 0.5),
        linear_velocity: Vector3::new(0.5, 0.1, -0.2),
        angular_velocity: Vector3::new(0.3, -0.4, 1.0),
    };
    assert_eq!(ekf.reset_from_pelvis(&pelvis), EkfStatus::Ok);
    let out = ekf.pelvis_state();
    assert!((out.position - pelvis.position).amax() < 1e-14);
    assert!(out.orientation.angle_to(&pelvis.orientation) < 1e-14);
    assert!((out.linear_velocity - pelvis.linear_velocity).amax() < 1e-14);
    assert!((out.angular_velocity - pelvis.angular_velocity).amax() < 1e-14);
    // IMU position = pelvis + R r_imu; IMU velocity = v + ω × (R r_imu).
    let lever = pelvis.orientation * Vector3::from(s.imu_position_in_pelvis);
    assert!((ekf.state().position - (pelvis.position + lever)).amax() < 1e-14);
    let w_world = pelvis.orientation * pelvis.angular_velocity;
    assert!((ekf.state().velocity - (pelvis.linear_velocity + w_world.cross(&lever))).amax() < 1e-14);
    let qpos = out.qpos();
    assert_eq!(qpos[3], out.orientation.quaternion().w);
    assert_eq!(out.qvel()[5], out.angular_velocity.z);
}
