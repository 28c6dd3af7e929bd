//! The fault matrix (bins/README.md): a scripted robot behind the mock transport on packet time
//! (tests/common), driving `Robot` through every `DampReason` and back. Each case asserts the
//! torques sent (within the joint-side limits; the fallback's decay, damping −K_d·q̇ or zero where
//! due), the mode and reason, and the safety events logged.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;
use cassie_io::CommandMsg;
use cassie_io::model::NUM_MOTORS;
use cassie_robot::safety::{DampReason, Mode, SafetySettings};
use common::{Options, RATE, Rig, damping_at, rig};

fn nominal() -> Rig {
    rig(Options::default()).running()
}

fn assert_damping(tau: &[f64; NUM_MOTORS]) {
    assert_eq!(*tau, damping_at(RATE), "damping −K_d·q̇ at {RATE} rad/s");
}

/// Bad data for `n` packets: the fallback decays the last good torque; a good packet runs again.
fn fallback_then_back(r: &mut Rig, n: usize, edit: impl Fn(&mut cassie_io::CassieOut)) {
    let last_good = r.packet();
    let mut prev = last_good;
    for k in 0..n {
        let tau = r.packet_with(&edit);
        assert_eq!(r.mode(), (Mode::Fallback, None), "bad packet {k}");
        for i in 0..NUM_MOTORS {
            assert!(tau[i].abs() < prev[i].abs() || prev[i] == 0.0, "decaying: {tau:?} after {prev:?}");
            assert!(tau[i].signum() * last_good[i].signum() >= 0.0, "same sign as the last good torque");
        }
        prev = tau;
    }
    assert_eq!(r.events(), [("fallback", "")]);
    r.packet();
    assert_eq!(r.mode(), (Mode::Running, None));
    assert_eq!(r.events(), [("running", "")]);
}

/// The bad data persists beyond the fallback (20 packets): damping, latched, until the radio's
/// re-arm edge.
fn latches_bad_data_until_rearmed(r: &mut Rig, edit: impl Fn(&mut cassie_io::CassieOut)) {
    for _ in 0..20 {
        r.packet_with(&edit);
    }
    assert_eq!(r.mode(), (Mode::Fallback, None));
    let tau = r.packet_with(&edit);
    assert_eq!(r.mode(), (Mode::Damping, Some(DampReason::BadData)));
    // Damping from the last good packet's q̇ (an invalid packet's values are never used).
    assert_damping(&tau);
    assert_eq!(r.events(), [("fallback", ""), ("damping", "bad_data")]);
    assert_damping(&r.packets(100));
    assert_eq!(r.mode(), (Mode::Damping, Some(DampReason::BadData)), "latched: good data does not re-arm");
    r.radio_rearm();
    assert_eq!(r.mode(), (Mode::Running, None));
    let ev = r.events();
    assert_eq!(ev.last(), Some(&("running", "")), "{ev:?}");
}

#[test]
fn nan_inf_and_out_of_range_encoders_go_through_the_fallback() {
    let mut r = nominal();
    fallback_then_back(&mut r, 5, |o| o.left_leg.knee_drive.position = f64::NAN);
    fallback_then_back(&mut r, 5, |o| o.right_leg.foot_joint.velocity = f64::INFINITY);
    fallback_then_back(&mut r, 5, |o| o.right_leg.tarsus_joint.position = 3.5);
    fallback_then_back(&mut r, 1, |o| o.pelvis.radio.channel[3] = f64::NAN);
    let f = r.robot.bad_fields;
    assert_eq!(f.get("leftLeg.kneeDrive.position"), 5);
    assert_eq!(f.get("rightLeg.footJoint.velocity"), 5);
    assert_eq!(f.get("rightLeg.tarsusJoint.position"), 5);
    assert_eq!(f.get("pelvis.radio.channel"), 1);
    assert_eq!(r.robot.counters.invalid, 16);
    latches_bad_data_until_rearmed(&mut r, |o| o.left_leg.knee_drive.position = f64::NAN);
}

#[test]
fn a_bad_bool_byte_is_invalid_data_naming_the_field() {
    let mut r = nominal();
    fallback_then_back(&mut r, 3, |o| o.is_calibrated = 2);
    fallback_then_back(&mut r, 3, |o| o.pelvis.radio.receiver_medulla_signal_good = 0xff);
    assert_eq!(r.robot.bad_fields.get("isCalibrated"), 3);
    assert_eq!(r.robot.bad_fields.get("pelvis.radio.receiverMedullaSignalGood"), 3);
    assert_eq!(r.robot.last_invalid, "pelvis.radio.receiverMedullaSignalGood");
}

#[test]
fn a_bad_imu_field_spoils_the_imu_sample_not_the_encoders() {
    let mut r = nominal();
    // A saturating accelerometer (an impact) for 10 packets: clipped, the packet stays good.
    for _ in 0..10 {
        r.packet_with(|o| o.pelvis.vector_nav.linear_acceleration = [3.0, 0.0, 200.0]);
        assert_eq!(r.mode(), (Mode::Running, None));
        assert!(r.last().good, "{}", r.last().estimator);
        assert_eq!(r.last().estimator, "ok");
    }
    // A non-finite gyro for 5: held at the last good reading.
    for _ in 0..5 {
        r.packet_with(|o| o.pelvis.vector_nav.angular_velocity[2] = f64::NAN);
        assert_eq!((r.mode(), r.last().estimator), ((Mode::Running, None), "ok"));
    }
    // A bad orientation is not read after initialisation: only counted.
    r.packet_with(|o| o.pelvis.vector_nav.orientation = [2.0, 0.0, 0.0, 0.0]);
    assert_eq!(r.mode(), (Mode::Running, None));
    assert!(r.events().is_empty(), "no fallback, no damping");
    let f = r.robot.bad_fields;
    assert_eq!(f.get("pelvis.vectorNav.linearAcceleration"), 10);
    assert_eq!(f.get("pelvis.vectorNav.angularVelocity"), 5);
    assert_eq!(f.get("pelvis.vectorNav.orientation"), 1);
    assert_eq!((r.robot.counters.imu_repaired, r.robot.counters.invalid, r.robot.counters.bad), (15, 0, 0));
    // The encoders still reach the estimator while the IMU is bad: a knee moved in those packets
    // is in the estimate.
    let knee = r.out.left_leg.knee_drive.position;
    r.packet_with(|o| {
        o.left_leg.knee_drive.position = knee + 0.01;
        o.pelvis.vector_nav.linear_acceleration = [0.0, 0.0, f64::INFINITY];
    });
    let est = r.robot.estimate().expect("estimate");
    assert!((est.q[7 + 3] - (knee + 0.01)).abs() < 1e-9, "{} vs {}", est.q[10], knee + 0.01);
    // An IMU bad for longer than 40 packets in a row: bad data (fallback, then damping).
    let mut first_bad = None;
    for k in 0..80 {
        r.packet_with(|o| o.pelvis.vector_nav.angular_velocity = [f64::NAN; 3]);
        if first_bad.is_none() && r.mode().0 != Mode::Running {
            first_bad = Some(k);
        }
    }
    assert_eq!(first_bad, Some(39), "the 41st repaired packet in a row (one came before) is bad");
    assert_eq!(r.mode(), (Mode::Damping, Some(DampReason::BadData)));
    assert_eq!(r.events(), [("fallback", ""), ("damping", "bad_data")]);
}

#[test]
fn repeated_stale_and_gapped_sequence_numbers() {
    let mut r = nominal();
    let t0 = r.robot.time();
    r.packet_seq(0, |_| {}); // repeated
    assert_eq!(r.mode(), (Mode::Fallback, None));
    assert_eq!(r.robot.time(), t0, "a repeated number does not advance packet time");
    r.packet();
    assert_eq!(r.mode(), (Mode::Running, None));
    r.packet_seq(255, |_| {}); // one back: stale
    assert_eq!(r.mode(), (Mode::Fallback, None));
    r.packet_seq(2, |_| {});
    assert_eq!(r.mode(), (Mode::Running, None));
    assert_eq!(r.events(), [("fallback", ""), ("running", ""), ("fallback", ""), ("running", "")]);
    assert_eq!(r.robot.counters.seq_bad, 2);
    // A gap of 5 lost: still running, packet time advances by 6 periods.
    let t1 = r.robot.time();
    r.packet_seq(6, |_| {});
    assert_eq!(r.mode(), (Mode::Running, None));
    assert!((r.robot.time() - t1 - 6.0 * 0.0005).abs() < 1e-12);
    // A jump of 40 or more is a peer restart: latched until re-armed.
    let tau = r.packet_seq(41, |_| {});
    assert_eq!(r.mode(), (Mode::Damping, Some(DampReason::PeerRestart)));
    assert_damping(&tau);
    assert_eq!(r.events(), [("damping", "peer_restart")]);
    r.packets(50);
    assert_eq!(r.mode(), (Mode::Damping, Some(DampReason::PeerRestart)));
    r.radio_rearm();
    assert_eq!(r.mode(), (Mode::Running, None));
}

#[test]
fn a_burst_of_lost_packets_is_bridged_by_the_estimator() {
    // 18 packets lost (9 ms, as the bridge's link drops them at speed): the sample after the gap
    // is propagated across it, the packet is good and the gait goes on.
    let mut r = nominal();
    let t1 = r.robot.time();
    r.packet_seq(19, |_| {});
    assert!((r.robot.time() - t1 - 19.0 * 0.0005).abs() < 1e-12);
    assert_eq!(r.last().estimator, "bridged_gap");
    assert_eq!(r.mode(), (Mode::Running, None));
    assert_eq!((r.robot.counters.estimator_bridged, r.robot.counters.estimator_bad, r.robot.counters.bad), (1, 0, 0));
    r.packet();
    assert_eq!(r.last().estimator, "ok");
}

#[test]
fn silence_beyond_the_watchdog_damps_and_a_long_one_latches_a_restart() {
    let mut r = nominal();
    // 5 ms (the watchdog) of silence sends nothing new; beyond it, damping from the last q̇.
    let sent = r.silence(12);
    assert_eq!(sent.len(), 12 - 5, "keepalives after the watchdog expired: {}", sent.len());
    for tau in &sent {
        assert_damping(tau);
    }
    assert_eq!((r.last().mode, r.last().reason), (Mode::Damping as u8, "watchdog"));
    assert_eq!(r.events(), [("watchdog", "watchdog")]);
    assert_eq!(r.robot.counters.watchdog, 7);
    // Packets resume within the restart gap (50 ms): running again, not latched.
    r.packet();
    assert_eq!(r.mode(), (Mode::Running, None));
    assert_eq!(r.events(), [("running", "")]);
    // Beyond 50 ms of damping from a stale q̇, zero torque; on return, a latched peer restart.
    let sent = r.silence(80);
    let zero_from = sent.iter().position(|t| *t == [0.0; NUM_MOTORS]).expect("zero after 50 ms");
    assert!(sent[..zero_from].iter().all(|t| *t == damping_at(RATE)));
    assert!(sent[zero_from..].iter().all(|t| *t == [0.0; NUM_MOTORS]));
    assert_eq!(zero_from, 50 - 5, "damping while the last q̇ is ≤ 50 ms old (keepalive each ms)");
    r.packet();
    assert_eq!(r.mode(), (Mode::Damping, Some(DampReason::PeerRestart)));
    let ev = r.events();
    assert_eq!(ev, [("watchdog", "watchdog"), ("damping", "peer_restart")]);
    r.radio_rearm();
    assert_eq!(r.mode(), (Mode::Running, None));
}

#[test]
fn kill_switch_and_radio_signal_flags() {
    let mut r = nominal();
    let tau = r.packet_with(|o| o.pelvis.radio.channel[8] = 0.0);
    assert_eq!(r.mode(), (Mode::Damping, Some(DampReason::KillSwitch)));
    assert_damping(&tau);
    assert_eq!(r.events(), [("damping", "kill_switch")]);
    r.packet();
    assert_eq!(r.mode(), (Mode::Running, None), "SA back to 1 after being 0: the re-arm edge");
    assert_eq!(r.events(), [("running", "")]);
    for flag in 0..2 {
        r.packet_with(|o| {
            let radio = &mut o.pelvis.radio;
            if flag == 0 { radio.radio_receiver_signal_good = 0 } else { radio.receiver_medulla_signal_good = 0 }
        });
        assert_eq!(r.mode(), (Mode::Damping, Some(DampReason::KillSwitch)), "flag {flag}");
        r.packet();
        assert_eq!(r.mode(), (Mode::Running, None));
    }
}

#[test]
fn not_armed_at_start_until_the_radio_edge() {
    let mut r = rig(Options { safety: SafetySettings::default(), ..Options::default() });
    let tau = r.packets(50);
    assert_eq!(r.mode(), (Mode::Damping, Some(DampReason::NotArmed)));
    assert_damping(&tau);
    assert!(r.events().is_empty(), "the initial state is not a transition");
    r.packet_with(|o| o.pelvis.radio.channel[8] = -1.0);
    assert_eq!(r.mode(), (Mode::Damping, Some(DampReason::KillSwitch)));
    r.packet();
    assert_eq!(r.mode(), (Mode::Running, None));
    assert_eq!(r.events(), [("damping", "kill_switch"), ("running", "")]);
}

#[test]
fn not_calibrated_drive_fault_and_critical_codes() {
    let mut r = nominal();
    let tau = r.packet_with(|o| o.is_calibrated = 0);
    assert_eq!(r.mode(), (Mode::Damping, Some(DampReason::NotCalibrated)));
    assert_damping(&tau);
    r.packets(10);
    assert_eq!(r.mode(), (Mode::Damping, Some(DampReason::NotCalibrated)), "latched");
    r.radio_rearm();
    assert_eq!(r.mode(), (Mode::Running, None));
    assert_eq!(r.events(), [("damping", "not_calibrated"), ("running", "")]);

    let tau = r.packet_with(|o| o.right_leg.knee_drive.status_word |= 1 << 3);
    assert_eq!(r.mode(), (Mode::Damping, Some(DampReason::DriveFault)));
    assert_damping(&tau);
    // A 600-series diagnostic code blocks the re-arm; once cleared, the edge arms.
    r.packet_with(|o| {
        o.pelvis.radio.channel[8] = 0.0;
        o.messages[0] = 610;
    });
    r.packet_with(|o| o.messages[0] = 610);
    assert_eq!(r.mode(), (Mode::Damping, Some(DampReason::DriveFault)), "no arming with a critical code");
    r.radio_rearm();
    assert_eq!(r.mode(), (Mode::Running, None));
    assert_eq!(r.events(), [("damping", "drive_fault"), ("running", "")]);
}

#[test]
fn the_velocity_trip_damps_at_the_caps() {
    let mut r = nominal();
    let fast = 25.0; // > 20 rad/s on the left knee
    let tau = r.packet_with(|o| {
        let mut js = o.joint_state();
        js.velocity[3] = fast;
        o.set_joint_state(&js);
    });
    assert_eq!(r.mode(), (Mode::Damping, Some(DampReason::VelocityTrip)));
    // −5 · 25 = −125 N·m, capped at 100, within the knee's limit; the other motors at RATE.
    let mut want = damping_at(RATE);
    want[3] = -100.0;
    assert_eq!(tau, want);
    assert_eq!(r.events(), [("damping", "velocity_trip")]);
    r.packets(10);
    assert_eq!(r.mode(), (Mode::Damping, Some(DampReason::VelocityTrip)));
    r.radio_rearm();
    assert_eq!(r.mode(), (Mode::Running, None));
}

#[test]
fn shutdown_is_final() {
    let mut r = nominal();
    r.robot.supervisor.trip(DampReason::Shutdown);
    assert_damping(&r.packet());
    assert_eq!(r.mode(), (Mode::Damping, Some(DampReason::Shutdown)));
    r.radio_rearm();
    assert_eq!(r.mode(), (Mode::Damping, Some(DampReason::Shutdown)), "nothing re-arms a shutdown");
    assert_eq!(r.events(), [("damping", "shutdown")]);
}

#[test]
fn an_estimator_that_rejects_its_corrections_is_bad_data() {
    // Injected: both feet always in contact (any spring deflection counts), and contact points
    // farther than 5 cm from the IMU refused: every correction is rejected.
    let mut est = estimator::EstimatorSettings::default();
    est.ekf.max_contact_distance = 0.05;
    est.ekf.contact.knee_threshold = 1.0;
    est.ekf.contact.heel_threshold = 1.0;
    let mut r = rig(Options { estimator: est, ..Options::default() });
    r.packets(25);
    assert_eq!(r.last().estimator, "correction_rejected_measurement");
    assert_eq!(r.mode(), (Mode::Damping, Some(DampReason::BadData)));
    assert!(r.robot.counters.estimator_bad >= 20);
    // The first packet initialises the filter (nothing to correct yet): running, then bad data.
    assert_eq!(r.events(), [("running", ""), ("fallback", ""), ("damping", "bad_data")]);
    r.radio_rearm();
    assert_eq!(r.mode(), (Mode::Damping, Some(DampReason::BadData)), "no re-arm on bad data");
    assert_damping(&r.packet());
}

#[test]
fn a_failing_qp_goes_through_the_osc_fallback_to_damping() {
    // Injected: one iteration and no screening, so every solve ends at the iteration cap.
    let mut c = controller::Controller::shipped().unwrap().settings().clone();
    c.osc.max_iter = 1;
    c.osc.screen_constraints = false;
    let mut r = rig(Options { controller: c, ..Options::default() });
    let mut decaying = 0;
    for _ in 0..400 {
        r.packet();
        if r.mode() == (Mode::Running, None) && r.robot.controller().record().qp_path_solver_calls() > 0 {
            decaying += 1;
        }
    }
    assert!(r.robot.counters.qp_fallback > 40, "{:?}", r.robot.counters);
    assert!(decaying > 0);
    assert_eq!(r.mode(), (Mode::Damping, Some(DampReason::BadData)), "the OSC reached damping: latched");
    let ev = r.events();
    assert_eq!(ev.last(), Some(&("damping", "bad_data")), "{ev:?}");
    assert_damping(&r.packet());
}

#[test]
fn a_command_the_controller_refuses_is_reported_and_the_gait_goes_on() {
    // A command outside the controller's supported range (a constant command never passes the
    // CLI's check; the controller is the last line): refused on every tick, reported in the
    // status and the events; the robot keeps running on the last accepted command (zero).
    let mut r = rig(Options { command: [50.0, 0.0, 0.0], ..Options::default() });
    let status = cassie_robot::status::StatusSlot::new();
    r.robot.set_status_slot(status.clone());
    let tau = r.packets(400);
    assert_eq!(r.mode(), (Mode::Running, None));
    assert!(tau.iter().any(|t| t.abs() > 1.0));
    assert!(r.robot.counters.controller_command_rejections >= 190, "{:?}", r.robot.counters);
    assert!(status.load().has(cassie_io::status::FLAG_COMMAND_REJECTED));
    let ev = r.events();
    assert_eq!(ev.iter().filter(|e| e.0 == "command_refused_by_controller").count(), 1, "{ev:?}");
    assert!(ev.contains(&("command_refused_by_controller", "vx")), "{ev:?}");
}

// ------------------------------------------------------------------------- the command service

fn service() -> Rig {
    let mut r = rig(Options { service: true, ..Options::default() });
    r.send_command(|s| CommandMsg::velocity(s, 0.5, 0.0, 0.0));
    r.running()
}

#[test]
fn command_service_faults() {
    let mut r = service();
    assert_eq!(r.robot.command(), [0.5, 0.0, 0.0]);
    // Invalid and stale commands are rejected, logged by field, never applied; the gait goes on.
    r.send_command(|s| CommandMsg::velocity(s, f64::NAN, 0.0, 0.0));
    r.packet();
    assert_eq!((r.mode(), r.robot.command()), ((Mode::Running, None), [0.5, 0.0, 0.0]));
    assert_eq!(r.events(), [("command_rejected", "vx")]);
    let status = cassie_robot::status::StatusSlot::new();
    r.robot.set_status_slot(status.clone());
    r.send_command(|s| CommandMsg::velocity(s, 50.0, 0.0, 0.0));
    r.packet();
    assert!(status.load().has(cassie_io::status::FLAG_COMMAND_REJECTED), "the status says a command was rejected");
    assert_eq!(status.load().command, [0.5, 0.0, 0.0], "and the command in use is the last valid one");
    r.tx.as_mut().map(|t| cassie_io::CommandSender::send_command(t, &CommandMsg::velocity(3, 1.0, 0.0, 0.0)).unwrap());
    r.packet();
    assert_eq!(r.events(), [("command_rejected", "vx"), ("command_rejected", "stale_seq")]);
    r.send_command(|s| CommandMsg::velocity(s, 0.5, 0.0, 0.0).with_rearm().with_damp());
    r.packet();
    assert_eq!(r.events(), [("command_rejected", "requests")]);
    r.send_command(|s| CommandMsg::velocity(s, 0.6, 0.0, 0.0));
    r.packet();
    assert!(!status.load().has(cassie_io::status::FLAG_COMMAND_REJECTED));
    assert_eq!((r.mode(), r.robot.command()), ((Mode::Running, None), [0.6, 0.0, 0.0]));
    let k = r.robot.commands.counters;
    assert_eq!((k.accepted, k.rejected, k.stale), (2, 4, 1));
    // The timeout: no accepted command for 0.5 s → velocity command 0, still running.
    r.packets(1100);
    assert_eq!((r.mode(), r.robot.command()), ((Mode::Running, None), [0.0; 3]));
    assert_eq!(r.events(), [("command_timeout", "")]);
    // A damp request latches; a re-arm request after a plain command re-arms.
    r.send_command(|s| CommandMsg::velocity(s, 0.2, 0.0, 0.0).with_damp());
    let tau = r.packet();
    assert_eq!(r.mode(), (Mode::Damping, Some(DampReason::OperatorDamp)));
    assert_damping(&tau);
    r.radio_rearm();
    assert_eq!(r.mode(), (Mode::Damping, Some(DampReason::OperatorDamp)), "the radio does not re-arm here");
    r.send_command(|s| CommandMsg::velocity(s, 0.2, 0.0, 0.0));
    r.send_command(|s| CommandMsg::velocity(s, 0.2, 0.0, 0.0).with_rearm());
    r.packet();
    assert_eq!(r.mode(), (Mode::Running, None));
    let ev = r.events();
    assert!(ev.contains(&("command_damp_request", "")) && ev.contains(&("command_rearm_request", "")), "{ev:?}");
    assert_eq!(ev.last(), Some(&("running", "")));
}

/// A command receiver whose link fails (a transport error, not an invalid command).
struct Broken;
impl cassie_io::CommandReceiver for Broken {
    fn recv_command(&mut self) -> Result<Option<CommandMsg>, cassie_io::TransportError> {
        Err(cassie_io::TransportError::Io(std::io::ErrorKind::BrokenPipe))
    }
    fn command_stats(&self) -> cassie_io::CommandStats {
        cassie_io::CommandStats::default()
    }
}

#[test]
fn a_broken_command_link_times_out_to_zero_without_damping() {
    let mut r = service();
    r.robot.set_command_receiver(Box::new(Broken));
    r.packets(1100);
    assert_eq!((r.mode(), r.robot.command()), ((Mode::Running, None), [0.0; 3]));
    assert_eq!(r.robot.counters.command_errors, 1100);
    assert_eq!(r.events(), [("command_timeout", "")]);
}
