//! The 2 kHz loop over any [`ControllerTransport`], and the shutdown sequence.
//!
//! [`poll_once`] and [`keepalive`] take the time as an argument, so tests drive the loop on packet
//! time (a synthetic clock, no sleeps); [`iterate`] and [`run`] are the real-time loop around them.

use crate::robot::{Incoming, Robot};
use crate::safety::{DampReason, damping_torques};
use cassie_io::model::NUM_MOTORS;
use cassie_io::{CassieUserIn, ControllerTransport, TransportError};
use std::panic::{AssertUnwindSafe, catch_unwind};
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

/// What the loop did.
#[derive(Clone, Copy, Debug, Default)]
pub struct LoopStats {
    /// Receive or send errors other than invalid payloads.
    pub transport_errors: u64,
    /// Why the loop ended ("signal", "duration" or "panic").
    pub ended_by: &'static str,
    /// A panic (on the loop or another thread) ended the loop: the shutdown ran without the
    /// robot stack ([`crate::panic_guard`]).
    pub panicked: bool,
}

/// The process exit code for a loop that ended with `stats`: 0, or
/// [`crate::panic_guard::PANIC_EXIT_CODE`] after a panic.
pub fn exit_code(stats: &LoopStats) -> u8 {
    if stats.panicked { crate::panic_guard::PANIC_EXIT_CODE } else { 0 }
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

/// Polls the link once at `now`: if a packet arrived, answers it and returns true. Its latency
/// is `t_out` − `now`, with `t_out` read after the send (`Instant::now()`), or `now` itself with
/// `clock_latency = false` (deterministic tests on packet time).
pub fn poll_once<T: ControllerTransport>(
    robot: &mut Robot,
    link: &mut T,
    now: Instant,
    clock_latency: bool,
    stats: &mut LoopStats,
) -> bool {
    let Some(inc) = poll(link, stats) else { return false };
    let u = robot.on_packet(inc, now);
    send(link, &u, stats);
    robot.after_send(now, if clock_latency { Instant::now() } else { now });
    true
}

/// The keepalive at `now` (no packet since the last poll): once the watchdog has expired (or
/// before the first packet) sends the silence command (damping from the last q̇, later zero).
pub fn keepalive<T: ControllerTransport>(robot: &mut Robot, link: &mut T, now: Instant, stats: &mut LoopStats) {
    let wd = robot.supervisor.settings.watchdog_s;
    let since = robot.since_fresh(now);
    if since.is_none_or(|a| a > wd) {
        let reason = if since.is_some() { DampReason::Watchdog } else { DampReason::NotArmed };
        if since.is_some() {
            robot.counters.watchdog += 1;
        }
        let u = robot.on_silence(now, reason);
        send(link, &u, stats);
    }
}

/// One loop iteration: wait (spin, then yield) until a packet arrives or the keepalive is due,
/// then answer. Returns without blocking longer than `keepalive`.
pub fn iterate<T: ControllerTransport>(robot: &mut Robot, link: &mut T, s: &LoopSettings, stats: &mut LoopStats) {
    let start = Instant::now();
    loop {
        let t_in = Instant::now();
        if poll_once(robot, link, t_in, true, stats) {
            return;
        }
        let waited = t_in.saturating_duration_since(start);
        if waited >= s.keepalive {
            keepalive(robot, link, t_in, stats);
            return;
        }
        if waited < s.spin {
            core::hint::spin_loop();
        } else {
            std::thread::sleep(s.poll_sleep);
        }
    }
}

/// Runs until `stop` is set (or the duration passes, or a panic), then the shutdown sequence:
/// damping for `shutdown_damping` (answering packets with damping from the newest q̇), then zero
/// torque. Each iteration runs under `catch_unwind`; a panic there, or on any thread once
/// [`crate::panic_guard::install`] ran, ends the loop and the shutdown runs without the robot
/// stack (`stats.panicked`).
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
        if crate::panic_guard::raised() || catch_unwind(AssertUnwindSafe(|| iterate(robot, link, s, &mut stats))).is_err() {
            stats.ended_by = "panic";
            stats.panicked = true;
            break;
        }
    }
    if !stats.panicked {
        let clean = catch_unwind(AssertUnwindSafe(|| shutdown(robot, link, s, &mut stats))).is_ok();
        stats.panicked = !clean || crate::panic_guard::raised();
        if stats.panicked {
            stats.ended_by = "panic";
        }
        if clean {
            return stats;
        }
    }
    // After a panic: the same sequence without the robot stack (its state is suspect).
    if catch_unwind(AssertUnwindSafe(|| shutdown_untrusted(robot, link, s, &mut stats))).is_err() {
        // The link itself panicked: nothing more can be sent; Agility's core zeroes the torques
        // when user-in stops.
        stats.transport_errors += 1;
    }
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
        if poll_once(robot, link, t_in, true, stats) {
            // The supervisor is latched in damping: on_packet answered with damping from this packet.
            last_send = Instant::now();
        } else if last_send.elapsed() >= s.keepalive {
            send(link, &robot.damping_command(), stats);
            last_send = Instant::now();
        } else {
            std::thread::sleep(Duration::from_micros(50));
        }
    }
    robot.event("shutdown_zero", Some(DampReason::Shutdown));
    send_zero(link, s, stats);
}

fn send_zero<T: ControllerTransport>(link: &mut T, s: &LoopSettings, stats: &mut LoopStats) {
    let zero = CassieUserIn::from_motor_torques_unchecked(&[0.0; NUM_MOTORS]);
    for _ in 0..s.shutdown_zero_packets {
        send(link, &zero, stats);
        std::thread::sleep(Duration::from_micros(500));
    }
}

/// The shutdown after a panic: `Robot::on_packet` is not called again. Each packet is answered
/// with damping −K_d·q̇ from that packet's own drive velocities (the last known ones when a
/// packet is invalid or none came), for `shutdown_damping`; then zero torque.
pub fn shutdown_untrusted<T: ControllerTransport>(robot: &mut Robot, link: &mut T, s: &LoopSettings, stats: &mut LoopStats) {
    let safety = robot.supervisor.settings;
    let mut velocity = robot.motor_velocity();
    robot.supervisor.trip(DampReason::Shutdown);
    robot.event("panic_damping", Some(DampReason::Shutdown));
    robot.refresh_status();
    let damping =
        |v: &[f64; NUM_MOTORS]| CassieUserIn::from_motor_torques_clamped(&damping_torques(v, safety.damping_gain, safety.damping_cap));
    send(link, &damping(&velocity), stats);
    let t0 = Instant::now();
    let mut last_send = Instant::now();
    while t0.elapsed() < s.shutdown_damping {
        match link.recv_out() {
            Ok(Some(r)) => {
                for (v, d) in velocity.iter_mut().zip(r.msg.motors()) {
                    *v = d.velocity;
                }
                send(link, &damping(&velocity), stats);
                last_send = Instant::now();
            }
            Err(TransportError::Invalid { .. }) => {
                send(link, &damping(&velocity), stats);
                last_send = Instant::now();
            }
            Ok(None) | Err(_) if last_send.elapsed() >= s.keepalive => {
                send(link, &damping(&velocity), stats);
                last_send = Instant::now();
            }
            Ok(None) | Err(_) => std::thread::sleep(Duration::from_micros(50)),
        }
    }
    robot.event("panic_zero", Some(DampReason::Shutdown));
    send_zero(link, s, stats);
}
