//! The 2 kHz loop over any [`ControllerTransport`], and the shutdown sequence.

use crate::robot::{Incoming, Robot};
use crate::safety::DampReason;
use cassie_io::{CassieUserIn, ControllerTransport, TransportError};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Loop settings.
#[derive(Clone, Copy, Debug)]
pub struct LoopSettings {
    /// Busy-poll this long after each packet, then sleep `poll_sleep` between polls (run the
    /// binary with real-time priority, e.g. `chrt -f 40`, so the sleeps wake on time).
    pub spin: Duration,
    /// Sleep between polls after `spin`.
    pub poll_sleep: Duration,
    /// While silent, send a (damping or zero) command this often (cassiectrl sends every 1 ms).
    pub keepalive: Duration,
    /// Stop after this long (tests), if set.
    pub duration: Option<Duration>,
    /// Shutdown: damping for this long, then zero torque.
    pub shutdown_damping: Duration,
    /// Shutdown: zero-torque packets to send.
    pub shutdown_zero_packets: u32,
}

impl Default for LoopSettings {
    fn default() -> Self {
        Self {
            spin: Duration::from_micros(50),
            poll_sleep: Duration::from_micros(40),
            keepalive: Duration::from_millis(1),
            duration: None,
            shutdown_damping: Duration::from_millis(200),
            shutdown_zero_packets: 10,
        }
    }
}

/// Transport errors seen (not counted as packets).
#[derive(Clone, Copy, Debug, Default)]
pub struct LoopStats {
    /// Receive or send errors other than invalid payloads.
    pub transport_errors: u64,
    /// Why the loop ended ("signal" or "duration").
    pub ended_by: &'static str,
}

fn send<T: ControllerTransport>(link: &mut T, u: &CassieUserIn, stats: &mut LoopStats) {
    if link.send_user_in(u).is_err() {
        stats.transport_errors += 1;
    }
}

/// Polls once: `Some(incoming)` if a packet (valid or not) arrived.
fn poll<T: ControllerTransport>(link: &mut T, stats: &mut LoopStats) -> Option<Incoming> {
    match link.recv_out() {
        Ok(Some(r)) => Some(Incoming::Valid(r)),
        Ok(None) => None,
        Err(TransportError::Invalid { info, error }) => Some(Incoming::Invalid(info, error)),
        Err(_) => {
            stats.transport_errors += 1;
            None
        }
    }
}

/// One loop iteration: wait (spin, then yield) until a packet arrives or the keepalive is due,
/// then answer. Returns without blocking longer than `keepalive`.
pub fn iterate<T: ControllerTransport>(robot: &mut Robot, link: &mut T, s: &LoopSettings, stats: &mut LoopStats) {
    let start = Instant::now();
    loop {
        let t_in = Instant::now();
        if let Some(inc) = poll(link, stats) {
            let u = robot.on_packet(inc, t_in);
            send(link, &u, stats);
            robot.after_send(t_in, Instant::now());
            return;
        }
        let waited = t_in.saturating_duration_since(start);
        if waited >= s.keepalive {
            let wd = robot.supervisor.settings.watchdog_s;
            if robot.since_fresh(t_in).is_none_or(|a| a > wd) {
                if robot.since_fresh(t_in).is_some() {
                    robot.counters.watchdog += 1;
                }
                let reason = if robot.since_fresh(t_in).is_some() { DampReason::Watchdog } else { DampReason::NotArmed };
                let u = robot.on_silence(t_in, reason);
                send(link, &u, stats);
            }
            return;
        }
        if waited < s.spin {
            core::hint::spin_loop();
        } else {
            std::thread::sleep(s.poll_sleep);
        }
    }
}

/// Runs until `stop` is set (or the duration passes), then the shutdown sequence: damping for
/// `shutdown_damping` (answering packets with damping from the newest q̇), then zero torque.
pub fn run<T: ControllerTransport>(robot: &mut Robot, link: &mut T, s: &LoopSettings, stop: &AtomicBool) -> LoopStats {
    let mut stats = LoopStats::default();
    let t0 = Instant::now();
    loop {
        if stop.load(Ordering::Relaxed) {
            stats.ended_by = "signal";
            break;
        }
        if s.duration.is_some_and(|d| t0.elapsed() >= d) {
            stats.ended_by = "duration";
            break;
        }
        iterate(robot, link, s, &mut stats);
    }
    shutdown(robot, link, s, &mut stats);
    stats
}

/// Damping, then zero torque.
pub fn shutdown<T: ControllerTransport>(robot: &mut Robot, link: &mut T, s: &LoopSettings, stats: &mut LoopStats) {
    robot.supervisor.trip(DampReason::Shutdown);
    robot.event("shutdown_damping", Some(DampReason::Shutdown));
    robot.refresh_status();
    let t0 = Instant::now();
    let mut last_send = Instant::now();
    send(link, &robot.damping_command(), stats);
    while t0.elapsed() < s.shutdown_damping {
        let t_in = Instant::now();
        if let Some(inc) = poll(link, stats) {
            // The supervisor is latched in damping: on_packet answers with damping from this packet.
            let u = robot.on_packet(inc, t_in);
            send(link, &u, stats);
            robot.after_send(t_in, Instant::now());
            last_send = Instant::now();
        } else if last_send.elapsed() >= s.keepalive {
            send(link, &robot.damping_command(), stats);
            last_send = Instant::now();
        } else {
            std::thread::sleep(Duration::from_micros(50));
        }
    }
    robot.event("shutdown_zero", Some(DampReason::Shutdown));
    let zero = CassieUserIn::from_motor_torques_unchecked(&[0.0; 10]);
    for _ in 0..s.shutdown_zero_packets {
        send(link, &zero, stats);
        std::thread::sleep(Duration::from_micros(500));
    }
}
