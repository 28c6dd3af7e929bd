//! One generic suite over every transport (mock, iceoryx2 shared memory, UDP on 127.0.0.1), plus
//! transport-specific checks (UDP source/length filtering, shared-memory permissions).
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic
mod common;
use cassie_io::transport::mock;
use cassie_io::transport::udp::OUT_DATAGRAM_LEN;
use cassie_io::*;
use common::sample_out;
use std::net::UdpSocket;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

const T: Duration = Duration::from_secs(2);

fn unique_prefix(tag: &str) -> String {
    static N: AtomicUsize = AtomicUsize::new(0);
    format!("cassie_io_test/{}/{tag}/{}", std::process::id(), N.fetch_add(1, Ordering::Relaxed))
}

fn shm_pair() -> (ShmController, ShmRobot) {
    let s = ShmSettings::with_prefix(unique_prefix("suite"));
    let r = ShmRobot::new(&s).unwrap();
    let c = ShmController::new(&s).unwrap();
    (c, r)
}

fn udp_pair() -> (UdpController, UdpRobot) {
    let cs = UdpSocket::bind("127.0.0.1:0").unwrap();
    let rs = UdpSocket::bind("127.0.0.1:0").unwrap();
    let (ca, ra) = (cs.local_addr().unwrap(), rs.local_addr().unwrap());
    (UdpController::from_socket(cs, ra).unwrap(), UdpRobot::from_socket(rs, ca).unwrap())
}

fn recv_out<C: ControllerTransport>(c: &mut C) -> Result<Option<Received<CassieOut>>, TransportError> {
    c.recv_out_timeout(T)
}

fn cmd(k: f64) -> CassieUserIn {
    CassieUserIn::from_motor_torques_clamped(&[k, -k, 0.5 * k, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 0.25])
}

/// The generic suite: every check takes a fresh pair from `mk`.
fn suite<C: ControllerTransport, R: RobotTransport>(mk: impl Fn() -> (C, R)) {
    let o = sample_out();

    // Nothing sent: nothing received, without blocking.
    let (mut c, mut r) = mk();
    assert_eq!(c.recv_out(), Ok(None));
    assert_eq!(r.recv_user_in(), Ok(None));

    // Lockstep exchange: payloads arrive unchanged, statuses First then InOrder, acks echo.
    let (mut c, mut r) = mk();
    for k in 0..5u8 {
        r.send_out(&o).unwrap();
        let got = recv_out(&mut c).unwrap().unwrap();
        assert_eq!(got.msg, o);
        assert_eq!(got.info.status, if k == 0 { SeqStatus::First } else { SeqStatus::InOrder });
        let u = cmd(f64::from(k));
        c.send_user_in(&u).unwrap();
        let back = r.recv_user_in_timeout(T).unwrap().unwrap();
        assert_eq!(back.msg, u);
        assert_eq!(back.header.ack, got.header.seq, "controller echoes the robot's sequence number");
        if k > 0 {
            assert_eq!(back.info.status, SeqStatus::InOrder);
            assert_eq!(got.info.delay, 1, "one packet round trip");
        }
    }
    assert_eq!(c.recv_out(), Ok(None), "each message is delivered once");
    assert_eq!((c.stats().received, c.stats().sent, r.stats().received, r.stats().sent), (5, 5, 5, 5));

    // Two sends before a receive: the newest wins and the gap is reported.
    let (mut c, mut r) = mk();
    r.send_out(&o).unwrap();
    recv_out(&mut c).unwrap().unwrap();
    let mut o2 = o;
    o2.pelvis.medulla_counter = 2;
    r.send_out(&o).unwrap();
    r.send_out(&o2).unwrap();
    std::thread::sleep(Duration::from_millis(20));
    let got = recv_out(&mut c).unwrap().unwrap();
    assert_eq!(got.msg.pelvis.medulla_counter, 2);
    assert_eq!(got.info.status, SeqStatus::Gap { lost: 1 });
    assert_eq!(c.stats().lost, 1);

    // Repeated and stale sequence numbers are reported (and counted).
    let (mut c, mut r) = mk();
    let h = PacketHeader { seq: 40, ack: 0 };
    r.send_out_with_header(&o, h).unwrap();
    assert_eq!(recv_out(&mut c).unwrap().unwrap().info.status, SeqStatus::First);
    r.send_out_with_header(&o, h).unwrap();
    assert_eq!(recv_out(&mut c).unwrap().unwrap().info.status, SeqStatus::Repeated);
    r.send_out_with_header(&o, PacketHeader { seq: 37, ack: 0 }).unwrap();
    assert_eq!(recv_out(&mut c).unwrap().unwrap().info.status, SeqStatus::Stale);
    assert_eq!((c.stats().repeated, c.stats().stale), (1, 1));
    c.send_user_in_with_header(&cmd(1.0), PacketHeader { seq: 9, ack: 0 }).unwrap();
    r.recv_user_in_timeout(T).unwrap().unwrap();
    c.send_user_in_with_header(&cmd(1.0), PacketHeader { seq: 9, ack: 0 }).unwrap();
    assert_eq!(r.recv_user_in_timeout(T).unwrap().unwrap().info.status, SeqStatus::Repeated);

    // Bad data is a typed error naming the field; the link carries on.
    let (mut c, mut r) = mk();
    let mut bad = o;
    bad.left_leg.knee_drive.position = f64::NAN;
    r.send_out(&bad).unwrap();
    match recv_out(&mut c) {
        Err(TransportError::Invalid { error: DecodeError::NonFinite { field, .. }, .. }) => {
            assert_eq!(field.to_string(), "leftLeg.kneeDrive.position")
        }
        other => panic!("expected NonFinite, got {other:?}"),
    }
    let mut bad = o;
    bad.right_leg.tarsus_joint.position = 3.5;
    r.send_out(&bad).unwrap();
    match recv_out(&mut c) {
        Err(TransportError::Invalid { error: DecodeError::OutOfRange { field, value, .. }, .. }) => {
            assert_eq!((field.name, value), ("rightLeg.tarsusJoint.position", 3.5))
        }
        other => panic!("expected OutOfRange, got {other:?}"),
    }
    let mut bad = o;
    bad.pelvis.vector_nav.angular_velocity = [50.0, 0.0, 0.0];
    r.send_out(&bad).unwrap();
    assert!(matches!(recv_out(&mut c), Err(TransportError::Invalid { error: DecodeError::OutOfRange { .. }, .. })));
    r.send_out(&o).unwrap();
    assert_eq!(recv_out(&mut c).unwrap().unwrap().msg, o);
    assert_eq!(c.stats().invalid, 3);
    let mut u = cmd(1.0);
    u.torque[3] = f64::INFINITY;
    c.send_user_in(&u).unwrap();
    match r.recv_user_in_timeout(T) {
        Err(TransportError::Invalid { error: DecodeError::NonFinite { field, .. }, .. }) => assert_eq!(field.to_string(), "torque[3]"),
        other => panic!("expected NonFinite torque, got {other:?}"),
    }
}

#[test]
fn suite_mock() {
    suite(mock::pair);
}

#[test]
fn suite_shm() {
    suite(shm_pair);
}

#[test]
fn suite_udp() {
    suite(udp_pair);
}

#[test]
fn udp_drops_other_sources_and_wrong_lengths() {
    let o = sample_out();
    let cs = UdpSocket::bind("127.0.0.1:0").unwrap();
    let robot = UdpSocket::bind("127.0.0.1:0").unwrap();
    let intruder = UdpSocket::bind("127.0.0.1:0").unwrap();
    let ca = cs.local_addr().unwrap();
    let mut c = UdpController::from_socket(cs, robot.local_addr().unwrap()).unwrap();
    let mut good = [0u8; OUT_DATAGRAM_LEN];
    good[0] = 1;
    good[2..].copy_from_slice(&o.encode());
    // A valid datagram from another loopback port.
    intruder.send_to(&good, ca).unwrap();
    // Wrong lengths from the robot's address.
    for n in [0, 2, 60, OUT_DATAGRAM_LEN - 1, OUT_DATAGRAM_LEN + 1, 1500] {
        robot.send_to(&vec![0u8; n], ca).unwrap();
    }
    std::thread::sleep(Duration::from_millis(20));
    assert_eq!(c.recv_out(), Ok(None));
    let s = c.stats();
    assert_eq!((s.dropped_wrong_source, s.dropped_wrong_length, s.received), (1, 6, 0));
    robot.send_to(&good, ca).unwrap();
    let got = c.recv_out_timeout(T).unwrap().unwrap();
    assert_eq!((got.msg, got.header.seq), (o, 1));
    // The robot end filters the same way.
    let rs = UdpSocket::bind("127.0.0.1:0").unwrap();
    let ra = rs.local_addr().unwrap();
    let ctrl = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut r = UdpRobot::from_socket(rs, ctrl.local_addr().unwrap()).unwrap();
    let mut u = [0u8; 60];
    u[2..].copy_from_slice(&cmd(1.0).encode());
    intruder.send_to(&u, ra).unwrap();
    ctrl.send_to(&u[..59], ra).unwrap();
    ctrl.send_to(&u, ra).unwrap();
    let got = r.recv_user_in_timeout(T).unwrap().unwrap();
    assert_eq!(got.msg, cmd(1.0));
    assert_eq!((r.stats().dropped_wrong_source, r.stats().dropped_wrong_length), (1, 1));
}

#[test]
fn udp_default_settings_are_agilitys_addresses() {
    let c = UdpSettings::controller_default();
    assert_eq!((c.local.to_string(), c.peer.to_string()), ("10.10.10.100:25001".into(), "10.10.10.3:25000".into()));
    let r = UdpSettings::robot_default();
    assert_eq!((r.local, r.peer), (c.peer, c.local));
    assert_eq!((c.source, r.source), (None, None));
}

#[test]
fn udp_settings_bind_and_filter_on_the_configured_source() {
    let robot_tx = UdpSocket::bind("127.0.0.1:0").unwrap(); // the robot sends from here
    let robot_rx = UdpSocket::bind("127.0.0.1:0").unwrap(); // and listens here
    let settings = UdpSettings {
        local: "127.0.0.1:0".parse().unwrap(),
        peer: robot_rx.local_addr().unwrap(),
        source: Some(robot_tx.local_addr().unwrap()),
    };
    let mut c = UdpController::new(&settings).unwrap();
    let ca = c.local_addr().unwrap();
    let mut d = [0u8; OUT_DATAGRAM_LEN];
    d[2..].copy_from_slice(&sample_out().encode());
    robot_rx.send_to(&d, ca).unwrap(); // from the peer address, but not the configured source
    robot_tx.send_to(&d, ca).unwrap();
    assert_eq!(c.recv_out_timeout(T).unwrap().unwrap().msg, sample_out());
    assert_eq!(c.stats().dropped_wrong_source, 1);
    c.send_user_in(&cmd(1.0)).unwrap();
    let mut buf = [0u8; 100];
    robot_rx.set_read_timeout(Some(T)).unwrap();
    let (n, src) = robot_rx.recv_from(&mut buf).unwrap();
    assert_eq!((n, src), (60, ca));
    assert_eq!(&buf[2..60], &cmd(1.0).encode()[..]);
}

/// iceoryx2's files for our services are readable and writable by the owner only.
#[cfg(unix)]
#[test]
fn shm_segments_are_owner_only() {
    use std::os::unix::fs::{MetadataExt, PermissionsExt};
    let before: std::collections::HashSet<_> = list_iox_files().into_iter().collect();
    let (_c, _r) = shm_pair();
    let uid = std::fs::metadata("/proc/self").unwrap().uid();
    let new: Vec<_> = list_iox_files().into_iter().filter(|p| !before.contains(p)).collect();
    assert!(!new.is_empty(), "no iceoryx2 files found");
    let mut checked = 0;
    for p in &new {
        let Ok(m) = std::fs::metadata(p) else { continue }; // a parallel test may have removed it
        let mode = m.permissions().mode() & 0o777;
        eprintln!("{mode:o} {}", p.display());
        if p.to_string_lossy().ends_with(".global_mgmt") {
            // iceoryx2's machine-wide node-id counter (16 bytes, no payload): 0666 by design.
            continue;
        }
        if m.is_file() && m.uid() == uid {
            assert_eq!(mode & 0o077, 0, "{} has mode {mode:o}", p.display());
            checked += 1;
        }
    }
    assert!(checked > 0);
    eprintln!("checked {checked} iceoryx2 files, all owner-only");
}

#[cfg(unix)]
fn list_iox_files() -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![std::path::PathBuf::from("/dev/shm"), std::env::temp_dir().join("iceoryx2")];
    while let Some(d) = stack.pop() {
        let Ok(rd) = std::fs::read_dir(&d) else { continue };
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if d.starts_with(std::env::temp_dir()) || p.to_string_lossy().contains("iox2") {
                out.push(p);
            }
        }
    }
    out
}

/// Either end can restart: a new robot (or controller) end opens the same services and the link
/// resumes; the restarted sender's sequence numbers start over, which the receiver reports.
#[test]
fn shm_ends_survive_the_other_ends_restart() {
    let s = ShmSettings::with_prefix(unique_prefix("restart"));
    let o = sample_out();
    let mut c = ShmController::new(&s).unwrap();
    {
        let mut r = ShmRobot::new(&s).unwrap();
        for _ in 0..10 {
            r.send_out(&o).unwrap();
            recv_out(&mut c).unwrap().unwrap();
        }
    } // robot gone
    assert_eq!(c.recv_out(), Ok(None));
    c.send_user_in(&cmd(1.0)).unwrap(); // nobody listening: not an error
    let mut r = ShmRobot::new(&s).unwrap();
    r.send_out(&o).unwrap();
    let got = recv_out(&mut c).unwrap().unwrap();
    assert_eq!(got.msg, o);
    assert_eq!(got.info.status, SeqStatus::Stale, "sequence restarted at 1 after 10");
    c.send_user_in(&cmd(2.0)).unwrap();
    assert_eq!(r.recv_user_in_timeout(T).unwrap().unwrap().msg, cmd(2.0));
    drop(c);
    let mut c = ShmController::new(&s).unwrap();
    r.send_out(&o).unwrap();
    assert_eq!(recv_out(&mut c).unwrap().unwrap().info.status, SeqStatus::First);
}

/// Every byte value in every C `bool` field ([`cassie_io::Flag`]), through each transport: 0 and
/// 1 arrive and read as false/true, any other byte is rejected naming the field (never undefined
/// behaviour: the fields are `u8`, and shared memory is copied out as plain bytes).
fn every_flag_byte<C: ControllerTransport, R: RobotTransport>(c: &mut C, r: &mut R) {
    let o = sample_out();
    let mut n_invalid = 0;
    for (i, name) in FLAG_NAMES.iter().enumerate() {
        for v in 0..=255u8 {
            let mut bad = o;
            *bad.flags_mut()[i] = v;
            r.send_out(&bad).unwrap();
            match (v, recv_out(c)) {
                (0 | 1, Ok(Some(got))) => {
                    assert_eq!(got.msg.flags()[i], v, "{name}");
                    if *name == "isCalibrated" {
                        assert_eq!(got.msg.calibrated(), v == 1);
                    }
                }
                (_, Err(TransportError::Invalid { error: DecodeError::BadFlag { field, value }, .. })) if v > 1 => {
                    assert_eq!((field.name, value), (*name, v));
                    n_invalid += 1;
                }
                (_, other) => panic!("{name} = {v:#04x}: {other:?}"),
            }
        }
    }
    assert_eq!(n_invalid, FLAG_NAMES.len() * 254);
    assert_eq!(c.stats().invalid, n_invalid as u64);
}

#[test]
fn every_byte_in_every_flag_mock_shm_udp() {
    let (mut c, mut r) = mock::pair();
    every_flag_byte(&mut c, &mut r);
    let (mut c, mut r) = shm_pair();
    every_flag_byte(&mut c, &mut r);
    let (mut c, mut r) = udp_pair();
    every_flag_byte(&mut c, &mut r);
}

#[test]
fn an_imu_field_judged_per_field_does_not_reject_the_packet() {
    let (mut c, mut r) = mock::pair();
    c.set_limits(OutLimits { imu_per_field: true, ..OutLimits::default() });
    let mut o = sample_out();
    o.pelvis.vector_nav.linear_acceleration = [0.0, 0.0, 200.0];
    o.pelvis.vector_nav.angular_velocity[1] = f64::NAN;
    r.send_out(&o).unwrap();
    let got = recv_out(&mut c).unwrap().unwrap().msg;
    let check = validate_imu(&got, &OutLimits::default());
    assert!(matches!(check.accel, Err(DecodeError::OutOfRange { field, .. }) if field.name == "pelvis.vectorNav.linearAcceleration"));
    assert!(matches!(check.gyro, Err(DecodeError::NonFinite { field, .. }) if field.to_string() == "pelvis.vectorNav.angularVelocity[1]"));
    assert_eq!((check.orientation, check.aux), (Ok(()), Ok(())));
    // The default (strict) limits reject the same packet.
    let (mut c, mut r) = mock::pair();
    r.send_out(&o).unwrap();
    assert!(matches!(recv_out(&mut c), Err(TransportError::Invalid { .. })));
}
