//! Encode/decode of the packed formats and publish → receive latency of the transports.
//! Run: `cargo bench -p cassie-io`; results in `crates/cassie-io/BENCHMARKS.md`.
#![allow(missing_docs)]
use cassie_io::*;
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::net::UdpSocket;

fn standing() -> CassieOut {
    let mut o = CassieOut::sim_default();
    for leg in [&mut o.left_leg, &mut o.right_leg] {
        leg.hip_pitch_drive.position = 0.4973;
        leg.knee_drive.position = -1.1997;
        leg.foot_drive.position = -1.5968;
        leg.tarsus_joint.position = 1.4;
        leg.foot_joint.position = -1.5968;
    }
    CassieOut::decode_unchecked(&o.encode())
}

fn codec(c: &mut Criterion) {
    let o = standing();
    let bytes = o.encode();
    let mut buf = [0u8; CASSIE_OUT_PACKED_LEN];
    c.bench_function("cassie_out encode_to", |b| b.iter(|| black_box(&o).encode_to(&mut buf)));
    c.bench_function("cassie_out decode_unchecked", |b| b.iter(|| CassieOut::decode_unchecked(black_box(&bytes))));
    c.bench_function("cassie_out decode (checked)", |b| b.iter(|| CassieOut::decode(black_box(&bytes))));
    let u = CassieUserIn::from_motor_torques_clamped(&[1.0; 10]);
    let ub = u.encode();
    let mut ubuf = [0u8; CASSIE_USER_IN_PACKED_LEN];
    c.bench_function("cassie_user_in encode_to", |b| b.iter(|| black_box(&u).encode_to(&mut ubuf)));
    c.bench_function("cassie_user_in decode (checked)", |b| b.iter(|| CassieUserIn::decode(black_box(&ub))));
}

/// One robot-out publish followed by the controller's receive, same thread (so the figure is the
/// transport's own cost, without scheduler wake-up).
fn pub_recv<C: ControllerTransport, R: RobotTransport>(c: &mut C, r: &mut R, o: &CassieOut) -> Received<CassieOut> {
    r.send_out(o).ok();
    loop {
        if let Ok(Some(m)) = c.recv_out() {
            return m;
        }
    }
}

fn transports(cr: &mut Criterion) {
    let o = standing();
    let s = ShmSettings::with_prefix(format!("cassie_io_bench/{}", std::process::id()));
    let (mut r, mut c) = match (ShmRobot::new(&s), ShmController::new(&s)) {
        (Ok(r), Ok(c)) => (r, c),
        _ => return,
    };
    cr.bench_function("iceoryx2 robot_out publish->receive", |b| b.iter(|| pub_recv(&mut c, &mut r, &o)));
    let u = CassieUserIn::default();
    cr.bench_function("iceoryx2 user_in publish->receive", |b| {
        b.iter(|| {
            c.send_user_in(&u).ok();
            loop {
                if let Ok(Some(m)) = r.recv_user_in() {
                    break m;
                }
            }
        })
    });
    let (Ok(cs), Ok(rs)) = (UdpSocket::bind("127.0.0.1:0"), UdpSocket::bind("127.0.0.1:0")) else { return };
    let (Ok(ca), Ok(ra)) = (cs.local_addr(), rs.local_addr()) else { return };
    let (Ok(mut uc), Ok(mut ur)) = (UdpController::from_socket(cs, ra), UdpRobot::from_socket(rs, ca)) else { return };
    cr.bench_function("udp loopback robot_out send->receive", |b| b.iter(|| pub_recv(&mut uc, &mut ur, &o)));
}

/// Cross-thread latency: a robot thread publishes with its send time in the payload, the
/// controller thread spins on receive; reports the distribution (not a criterion bench).
fn cross_thread(_: &mut Criterion) {
    use std::time::Instant;
    let s = ShmSettings::with_prefix(format!("cassie_io_bench_x/{}", std::process::id()));
    let Ok(mut c) = ShmController::new(&s) else { return };
    let t0 = Instant::now();
    let h = std::thread::spawn(move || {
        let Ok(mut r) = ShmRobot::new(&s) else { return };
        let mut o = standing();
        for _ in 0..20_000 {
            o.pelvis.target_pc.task_execution_time = t0.elapsed().as_secs_f64() * 1e3; // ms, f64 in shm
            r.send_out(&o).ok();
            let until = Instant::now() + std::time::Duration::from_micros(100);
            while Instant::now() < until {}
        }
    });
    let mut lat = Vec::with_capacity(20_000);
    let deadline = Instant::now() + std::time::Duration::from_secs(10);
    while lat.len() < 19_000 && Instant::now() < deadline {
        if let Ok(Some(m)) = c.recv_out() {
            lat.push(t0.elapsed().as_secs_f64() * 1e3 - m.msg.pelvis.target_pc.task_execution_time);
        }
    }
    h.join().ok();
    if lat.is_empty() {
        return;
    }
    lat.sort_by(f64::total_cmp);
    let q = |p: f64| lat[((lat.len() - 1) as f64 * p) as usize] * 1e3;
    println!(
        "iceoryx2 cross-thread publish->receive (µs, n = {}): median {:.2}, p99 {:.2}, p99.9 {:.2}, max {:.2}",
        lat.len(),
        q(0.5),
        q(0.99),
        q(0.999),
        q(1.0)
    );
}

/// The command service as the robot binary uses it: one poll per packet, usually empty.
fn commands(cr: &mut Criterion) {
    let s = ShmSettings::with_prefix(format!("cassie_io_bench/{}/cmd", std::process::id()));
    let (mut r, mut p) = match (CommandSubscriber::new(&s, CommandLimits::default()), CommandPublisher::new(&s)) {
        (Ok(r), Ok(p)) => (r, p),
        _ => return,
    };
    cr.bench_function("iceoryx2 command receive (empty)", |b| b.iter(|| black_box(r.recv_command())));
    let mut seq = 0u64;
    cr.bench_function("iceoryx2 command publish->receive (validated)", |b| {
        b.iter(|| {
            seq += 1;
            if p.send_command(&CommandMsg::velocity(seq, 1.0, 0.0, 0.0)).is_err() {
                return None;
            }
            loop {
                if let Ok(Some(c)) = r.recv_command() {
                    break Some(black_box(c));
                }
            }
        })
    });
}

criterion_group!(benches, codec, transports, commands, cross_thread);
criterion_main!(benches);
