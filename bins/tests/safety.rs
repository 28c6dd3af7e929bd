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

// ---------------------------------------------------------------- the command service's rules

use cassie_io::{CommandLimits, CommandMsg};
use cassie_robot::command::{CommandLatch, CommandReject, CommandSettings, TimeoutChange};
use cassie_robot::safety::RearmSource;

fn service(arm_on_connect: bool) -> Supervisor {
    Supervisor::new(SafetySettings { arm_on_connect, rearm_source: RearmSource::Command, ..SafetySettings::default() })
}

#[test]
fn command_rearm_needs_a_fresh_request_after_the_latch() {
    let mut s = service(true);
    assert_eq!(s.on_packet(&facts(true)), Mode::Running);
    // A bridge restart latches.
    assert_eq!(s.on_packet(&PacketFacts { gap_s: 0.2, ..facts(true) }), Mode::Damping);
    assert_eq!(s.damping(), Some(DampReason::PeerRestart));
    // Velocity commands alone never re-arm.
    for _ in 0..100 {
        s.on_command(false, false);
        assert_eq!(s.on_packet(&facts(true)), Mode::Damping);
    }
    // A re-arm request after a plain command (both after the latch) re-arms on the next packet.
    s.on_command(true, false);
    assert_eq!(s.on_packet(&facts(true)), Mode::Running);
}

#[test]
fn a_held_rearm_flag_never_rearms_after_a_later_fault() {
    let mut s = service(false);
    s.on_command(false, false);
    s.on_command(true, false);
    assert_eq!(s.on_packet(&facts(true)), Mode::Running, "first arming by command");
    // The operator's station keeps sending the request in every message...
    for _ in 0..10 {
        s.on_command(true, false);
        assert_eq!(s.on_packet(&facts(true)), Mode::Running);
    }
    // ...then a fault latches: the held request must not re-arm.
    assert_eq!(s.on_packet(&PacketFacts { max_joint_rate: 30.0, ..facts(true) }), Mode::Damping);
    for _ in 0..1000 {
        s.on_command(true, false);
        assert_eq!(s.on_packet(&facts(true)), Mode::Damping, "held flag");
    }
    // Release, then press: re-arms.
    s.on_command(false, false);
    s.on_command(true, false);
    assert_eq!(s.on_packet(&facts(true)), Mode::Running);
}

#[test]
fn a_request_before_the_latch_does_not_count_and_is_used_once() {
    let mut s = service(true);
    s.on_packet(&facts(true));
    // Release and request arrive while running, then the restart packet latches: cleared.
    s.on_command(false, false);
    s.on_command(true, false);
    assert_eq!(s.on_packet(&PacketFacts { gap_s: 0.2, ..facts(true) }), Mode::Damping);
    assert_eq!(s.on_packet(&facts(true)), Mode::Damping, "the request came before the latch");
    // A request while something blocks arming is consumed by that packet (refused), not kept.
    s.on_command(false, false);
    s.on_command(true, false);
    assert_eq!(s.on_packet(&PacketFacts { calibrated: false, ..facts(true) }), Mode::Damping);
    assert!(s.rearm_refused());
    assert_eq!(s.on_packet(&facts(true)), Mode::Damping, "not held until the block clears");
    assert!(!s.rearm_refused());
}

#[test]
fn with_the_command_source_the_radio_kills_but_does_not_rearm() {
    let mut s = service(true);
    assert_eq!(s.on_packet(&facts(true)), Mode::Running);
    assert_eq!(s.on_packet(&facts(false)), Mode::Damping);
    assert_eq!(s.damping(), Some(DampReason::KillSwitch));
    assert_eq!(s.on_packet(&facts(true)), Mode::Damping, "SA's edge is not a re-arm here");
    // A re-arm command while SA is still off is refused; with SA back it arms.
    s.on_command(false, false);
    s.on_command(true, false);
    assert_eq!(s.on_packet(&facts(false)), Mode::Damping);
    s.on_command(false, false);
    s.on_command(true, false);
    assert_eq!(s.on_packet(&facts(true)), Mode::Running);
    // And with the radio source, commands never re-arm.
    let mut r = Supervisor::new(SafetySettings { arm_on_connect: true, ..SafetySettings::default() });
    r.on_packet(&facts(true));
    r.on_packet(&PacketFacts { gap_s: 0.2, ..facts(true) });
    r.on_command(false, false);
    r.on_command(true, false);
    assert_eq!(r.on_packet(&facts(true)), Mode::Damping);
}

#[test]
fn a_damp_request_latches_until_rearmed() {
    let mut s = service(true);
    s.on_packet(&facts(true));
    s.on_command(false, true);
    assert_eq!(s.on_packet(&facts(true)), Mode::Damping);
    assert_eq!(s.damping(), Some(DampReason::OperatorDamp));
    s.on_command(false, false);
    assert_eq!(s.on_packet(&facts(true)), Mode::Damping);
    s.on_command(true, false);
    assert_eq!(s.on_packet(&facts(true)), Mode::Running);
    // Damp works with the radio source too.
    let mut r = Supervisor::new(SafetySettings { arm_on_connect: true, ..SafetySettings::default() });
    r.on_packet(&facts(true));
    r.on_command(false, true);
    assert_eq!(r.on_packet(&facts(true)), Mode::Damping);
}

fn latch() -> CommandLatch {
    CommandLatch::new(CommandSettings { limits: CommandLimits::default(), timeout_s: 0.5 })
}

#[test]
fn latch_keeps_the_last_valid_command_and_rejects_invalid_ones() {
    let mut l = latch();
    assert_eq!(l.velocity(0.0).0, [0.0; 3], "nothing yet: zero");
    let c = CommandMsg::velocity(10, 1.0, 0.1, -0.2);
    assert_eq!(l.on_command(&c, 0.0), Ok(c));
    assert_eq!(l.velocity(0.01), ([1.0, 0.1, -0.2], TimeoutChange::Resumed));
    // Invalid: rejected, never applied, the latched command stays.
    let r = l.on_command(&CommandMsg::velocity(11, f64::NAN, 0.0, 0.0), 0.02).unwrap_err();
    assert_eq!(r.as_str(), "vx");
    let r = l.on_command(&CommandMsg::velocity(12, 1.0, 0.0, 5.0), 0.03).unwrap_err();
    assert!(matches!(r, CommandReject::Invalid(_)) && r.as_str() == "yaw_rate");
    assert_eq!(l.velocity(0.04).0, [1.0, 0.1, -0.2]);
    // Repeated or older sequence numbers: rejected as stale.
    assert_eq!(l.on_command(&CommandMsg::velocity(10, 0.5, 0.0, 0.0), 0.05), Err(CommandReject::StaleSeq { seq: 10, last: 10 }));
    assert_eq!(l.on_command(&CommandMsg::velocity(3, 0.5, 0.0, 0.0), 0.05).unwrap_err().as_str(), "stale_seq");
    assert_eq!(l.velocity(0.06).0, [1.0, 0.1, -0.2]);
    assert_eq!(l.on_command(&CommandMsg::velocity(13, 0.5, 0.0, 0.0), 0.07).map(|c| c.vx), Ok(0.5));
    assert_eq!(l.velocity(0.08).0, [0.5, 0.0, 0.0]);
    let k = l.counters;
    assert_eq!((k.accepted, k.rejected, k.stale), (2, 4, 2));
    assert_eq!(l.last_rejected, "stale_seq");
}

#[test]
fn latch_times_out_to_zero_and_resumes() {
    let mut l = latch();
    l.on_command(&CommandMsg::velocity(1, 1.5, 0.0, 0.0), 1.0).unwrap();
    assert_eq!(l.velocity(1.0), ([1.5, 0.0, 0.0], TimeoutChange::Resumed));
    assert_eq!(l.velocity(1.5), ([1.5, 0.0, 0.0], TimeoutChange::None), "at the timeout itself still valid");
    assert_eq!(l.velocity(1.5001), ([0.0; 3], TimeoutChange::TimedOut));
    assert_eq!(l.velocity(3.0), ([0.0; 3], TimeoutChange::None));
    // An invalid command does not refresh the timeout.
    assert!(l.on_command(&CommandMsg::velocity(2, f64::NAN, 0.0, 0.0), 3.1).is_err());
    assert_eq!(l.velocity(3.2).0, [0.0; 3]);
    l.on_command(&CommandMsg::velocity(3, 0.7, 0.0, 0.0), 3.3).unwrap();
    assert_eq!(l.velocity(3.3), ([0.7, 0.0, 0.0], TimeoutChange::Resumed));
    assert_eq!(l.counters.timeouts, 1);
}

#[test]
fn latch_counts_requests() {
    let mut l = latch();
    l.on_command(&CommandMsg::velocity(1, 0.0, 0.0, 0.0).with_rearm(), 0.0).unwrap();
    l.on_command(&CommandMsg::velocity(2, 0.0, 0.0, 0.0).with_damp(), 0.0).unwrap();
    let mut both = CommandMsg::velocity(3, 0.0, 0.0, 0.0).with_rearm();
    both = both.with_damp();
    assert_eq!(l.on_command(&both, 0.0).unwrap_err().as_str(), "requests");
    assert_eq!((l.counters.rearm_requests, l.counters.damp_requests, l.counters.rejected), (1, 1, 1));
}

#[test]
fn nothing_rearms_during_shutdown() {
    for source in [RearmSource::Radio, RearmSource::Command] {
        let mut s = Supervisor::new(SafetySettings { arm_on_connect: true, rearm_source: source, ..SafetySettings::default() });
        s.on_packet(&facts(true));
        s.on_packet(&PacketFacts { gap_s: 0.2, ..facts(true) }); // latched for another reason first
        s.trip(DampReason::Shutdown);
        s.on_packet(&facts(false)); // an SA edge...
        s.on_command(false, false); // ...and a command edge
        s.on_command(true, false);
        assert_eq!(s.on_packet(&facts(true)), Mode::Damping, "{source:?}");
        assert_eq!(s.on_packet(&facts(true)), Mode::Damping, "{source:?}");
    }
}

#[test]
fn reason_names_are_the_status_service_codes() {
    use cassie_robot::safety::DampReason::*;
    let all = [NotArmed, KillSwitch, Watchdog, PeerRestart, VelocityTrip, BadData, Shutdown, NotCalibrated, DriveFault, OperatorDamp];
    // Every code has a name in cassie-io's table (as_str indexes it), names are distinct, and code
    // 0 is left for "not damping".
    assert_eq!(cassie_io::status::REASON_NAMES.len(), all.len() + 1);
    let mut names: Vec<&str> = all.iter().map(|r| r.as_str()).collect();
    assert!(names.iter().all(|n| !n.is_empty()));
    assert_eq!((Watchdog.as_str(), OperatorDamp.as_str()), ("watchdog", "operator_damp"));
    names.sort_unstable();
    names.dedup();
    assert_eq!(names.len(), all.len());
}
