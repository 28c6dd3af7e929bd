//! The supervisor's rules: latched damping, re-arm only on SA's rising edge, trips, clamps.
#![allow(clippy::expect_used, clippy::unwrap_used)]

use cassie_robot::safety::{DampReason, Mode, PacketFacts, SafetySettings, Supervisor, clamp_torques, damping_torques};

fn facts(enabled: bool) -> PacketFacts {
    PacketFacts {
        motors_enabled: enabled,
        calibrated: true,
        critical_code: false,
        drive_fault: false,
        max_joint_rate: 1.0,
        good: true,
        gap_s: 0.0005,
        seq_lost: 0,
    }
}

#[test]
fn starts_disarmed_and_arms_only_on_a_rising_edge() {
    let mut s = Supervisor::new(SafetySettings::default());
    for _ in 0..100 {
        assert_eq!(s.on_packet(&facts(true)), Mode::Damping);
    }
    assert_eq!(s.on_packet(&facts(false)), Mode::Damping);
    assert_eq!(s.damping(), Some(DampReason::KillSwitch));
    assert_eq!(s.on_packet(&facts(true)), Mode::Running);
}

#[test]
fn arm_on_connect_arms_once_and_a_restart_latches() {
    let mut s = Supervisor::new(SafetySettings { arm_on_connect: true, ..SafetySettings::default() });
    assert_eq!(s.on_packet(&facts(true)), Mode::Running);
    let restart = PacketFacts { gap_s: 0.2, ..facts(true) };
    assert_eq!(s.on_packet(&restart), Mode::Damping);
    assert_eq!(s.damping(), Some(DampReason::PeerRestart));
    for _ in 0..1000 {
        assert_eq!(s.on_packet(&facts(true)), Mode::Damping, "never re-arms on its own");
    }
    s.on_packet(&facts(false));
    assert_eq!(s.on_packet(&facts(true)), Mode::Running);
}

#[test]
fn velocity_trip_and_bad_data_latch() {
    let mut s = Supervisor::new(SafetySettings { arm_on_connect: true, ..SafetySettings::default() });
    s.on_packet(&facts(true));
    let fast = PacketFacts { max_joint_rate: 25.0, ..facts(true) };
    assert_eq!(s.on_packet(&fast), Mode::Damping);
    assert_eq!(s.damping(), Some(DampReason::VelocityTrip));

    let mut s = Supervisor::new(SafetySettings { arm_on_connect: true, ..SafetySettings::default() });
    s.on_packet(&facts(true));
    s.set_last_good(&[10.0; 10]);
    let bad = PacketFacts { good: false, ..facts(true) };
    for k in 1..=20 {
        assert_eq!(s.on_packet(&bad), Mode::Fallback, "packet {k}");
        assert!(s.fallback_torques()[0] < 10.0 && s.fallback_torques()[0] > 0.0);
    }
    assert_eq!(s.on_packet(&bad), Mode::Damping);
    assert_eq!(s.damping(), Some(DampReason::BadData));
}

#[test]
fn clamps_and_damping_stay_within_limits() {
    let mut t = [1e9, -1e9, f64::NAN, 0.0, 50.0, 141.0, -216.2, 1.0, 216.0, -46.0];
    clamp_torques(&mut t);
    assert_eq!(t, [140.63, -140.63, 0.0, 0.0, 45.14, 140.63, -140.63, 1.0, 216.0, -45.14]);
    let d = damping_torques(&[100.0, -100.0, 1.0, -1.0, 30.0, f64::NAN, 0.0, 2.0, -2.0, 0.5], 5.0, 100.0);
    assert_eq!(d, [-100.0, 100.0, -5.0, 5.0, -45.14, 0.0, 0.0, -10.0, 10.0, -2.5]);
}

#[test]
fn critical_codes_block_arming_and_drive_faults_trip() {
    let mut s = Supervisor::new(SafetySettings::default());
    s.on_packet(&facts(false));
    let critical = PacketFacts { critical_code: true, ..facts(true) };
    assert_eq!(s.on_packet(&critical), Mode::Damping, "no arming with a 600-series code");
    s.on_packet(&facts(false));
    assert_eq!(s.on_packet(&facts(true)), Mode::Running);
    let fault = PacketFacts { drive_fault: true, ..facts(true) };
    assert_eq!(s.on_packet(&fault), Mode::Damping);
    assert_eq!(s.damping(), Some(DampReason::DriveFault));
}
