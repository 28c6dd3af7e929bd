//! Zero heap allocations per send/receive after set-up (counting allocator, this thread only).
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic
mod common;
use cassie_io::transport::mock;
use cassie_io::*;
use common::sample_out;
use std::net::UdpSocket;

#[global_allocator]
static GLOBAL: alloc_counter::CountingAllocator = alloc_counter::CountingAllocator;

const N: usize = 1000;

/// The counters are process-wide (only arming is per thread): serialise the tests of this file.
static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    LOCK.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

fn round_trips<C: ControllerTransport, R: RobotTransport>(c: &mut C, r: &mut R, n: usize) {
    let o = sample_out();
    let u = CassieUserIn::from_motor_torques_clamped(&[1.0; 10]);
    for _ in 0..n {
        r.send_out(&o).unwrap();
        // Spin (no timeout helper: Instant and yield do not allocate, but keep the loop minimal).
        let got = loop {
            if let Some(m) = c.recv_out().unwrap() {
                break m;
            }
        };
        assert!(!got.info.status.is_bad());
        c.send_user_in(&u).unwrap();
        loop {
            if r.recv_user_in().unwrap().is_some() {
                break;
            }
        }
    }
}

fn measure<C: ControllerTransport, R: RobotTransport>(name: &str, mut c: C, mut r: R) -> (usize, usize) {
    round_trips(&mut c, &mut r, 50); // warm-up
    alloc_counter::reset();
    alloc_counter::arm();
    round_trips(&mut c, &mut r, N);
    alloc_counter::disarm();
    let n = alloc_counter::count();
    let bytes = alloc_counter::bytes();
    eprintln!("{name}: {n} allocations ({bytes} bytes) over {N} round trips");
    (n, bytes)
}

#[test]
fn udp_send_receive_does_not_allocate() {
    let _g = serial();
    let cs = UdpSocket::bind("127.0.0.1:0").unwrap();
    let rs = UdpSocket::bind("127.0.0.1:0").unwrap();
    let (ca, ra) = (cs.local_addr().unwrap(), rs.local_addr().unwrap());
    let c = UdpController::from_socket(cs, ra).unwrap();
    let r = UdpRobot::from_socket(rs, ca).unwrap();
    assert_eq!(measure("udp", c, r), (0, 0));
}

/// iceoryx2 0.10 allocates once per send: `Publisher::loan_uninit` builds a 48-byte
/// `ChunkMutSharedState` through `ArcSyncPolicy::new` (iceoryx2 `sample_mut_uninit.rs`); receive
/// allocates nothing. This test pins that figure (two sends per round trip) so a change shows.
#[test]
fn shm_allocates_only_in_iceoryx2_loan() {
    let _g = serial();
    let s = ShmSettings::with_prefix(format!("cassie_io_test/{}/alloc", std::process::id()));
    let r = ShmRobot::new(&s).unwrap();
    let c = ShmController::new(&s).unwrap();
    let (n, bytes) = measure("shm", c, r);
    assert_eq!(n, 2 * N, "one allocation per send");
    assert_eq!(bytes, 48 * n);
}

#[test]
fn mock_send_receive_does_not_allocate() {
    let _g = serial();
    let (c, r) = mock::pair();
    assert_eq!(measure("mock", c, r), (0, 0));
}

#[test]
fn codec_and_conversions_do_not_allocate() {
    let _g = serial();
    let o = sample_out();
    let mut buf = [0u8; CASSIE_OUT_PACKED_LEN];
    alloc_counter::reset();
    alloc_counter::arm();
    let mut acc = 0.0;
    for _ in 0..N {
        o.encode_to(&mut buf);
        let d = CassieOut::decode(&buf).unwrap();
        acc += d.joint_state().position[3] + d.imu().accel[2];
        let u = CassieUserIn::from_motor_torques_clamped(&[f64::NAN; 10]);
        acc += CassieUserIn::decode(&u.encode()).unwrap().torque[0];
        let mut bad = buf;
        bad[424..428].copy_from_slice(&f32::NAN.to_le_bytes());
        assert!(CassieOut::decode(&bad).is_err());
    }
    alloc_counter::disarm();
    assert!(acc.is_finite());
    assert_eq!(alloc_counter::count(), 0);
}

/// Where iceoryx2 allocates: counts per operation (reported, not asserted).
#[test]
fn shm_allocations_per_operation() {
    let _g = serial();
    let s = ShmSettings::with_prefix(format!("cassie_io_test/{}/alloc_ops", std::process::id()));
    let mut r = ShmRobot::new(&s).unwrap();
    let mut c = ShmController::new(&s).unwrap();
    let o = sample_out();
    let u = CassieUserIn::default();
    let count = |f: &mut dyn FnMut()| {
        alloc_counter::reset();
        alloc_counter::arm();
        for _ in 0..100 {
            f();
        }
        alloc_counter::disarm();
        (alloc_counter::count(), alloc_counter::bytes())
    };
    round_trips(&mut c, &mut r, 10);
    let send_out = count(&mut || r.send_out(&o).unwrap());
    let recv_out = count(&mut || {
        r.send_out(&o).unwrap();
        c.recv_out().unwrap();
    });
    let recv_empty = count(&mut || assert!(c.recv_out().unwrap().is_none()));
    let send_in = count(&mut || c.send_user_in(&u).unwrap());
    eprintln!("per 100: send_out {send_out:?}, send_out+recv_out {recv_out:?}, empty recv {recv_empty:?}, send_user_in {send_in:?}");
}

/// The command service: receiving (what the robot binary does each packet) allocates nothing,
/// whether a command is waiting or not; sending allocates as robot-out's send does (iceoryx2's
/// loan). Pinned so a change in iceoryx2 shows.
#[test]
fn shm_command_receive_does_not_allocate() {
    let _g = serial();
    let s = ShmSettings::with_prefix(format!("cassie_io_test/{}/alloc_cmd", std::process::id()));
    let mut r = CommandSubscriber::new(&s, CommandLimits::default()).unwrap();
    let mut p = CommandPublisher::new(&s).unwrap();
    let c = CommandMsg::velocity(1, 1.0, 0.0, 0.0);
    for _ in 0..10 {
        p.send_command(&c).unwrap();
        while r.recv_command().unwrap().is_none() {}
    }
    let (mut recv_n, mut recv_bytes, mut got) = (0, 0, 0);
    let (mut send_n, mut send_bytes) = (0, 0);
    for k in 0..N {
        alloc_counter::reset();
        alloc_counter::arm();
        p.send_command(&CommandMsg::velocity(k as u64 + 2, 1.0, 0.0, 0.0)).unwrap();
        alloc_counter::disarm();
        send_n += alloc_counter::count();
        send_bytes += alloc_counter::bytes();
        alloc_counter::reset();
        alloc_counter::arm();
        let mut spins = 0;
        loop {
            if r.recv_command().unwrap().is_some() {
                got += 1;
                break;
            }
            spins += 1;
            if spins > 1_000_000 {
                break;
            }
        }
        assert!(r.recv_command().unwrap().is_none()); // an empty receive too
        alloc_counter::disarm();
        recv_n += alloc_counter::count();
        recv_bytes += alloc_counter::bytes();
    }
    eprintln!("command: send {send_n} allocations ({send_bytes} B), receive {recv_n} ({recv_bytes} B) over {N}");
    assert_eq!(got, N);
    assert_eq!((recv_n, recv_bytes), (0, 0), "receiving commands allocates nothing");
    assert_eq!((send_n, send_bytes), (N, 48 * N), "one 48-byte allocation per send (iceoryx2 loan)");
}
