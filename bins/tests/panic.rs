//! A panic is a damping event: on the loop (inside `Robot::on_packet`), on the status publisher
//! thread and on the MCAP writer thread. Each ends `run` with `ended_by = "panic"` and exit code 3,
//! after damping (−K_d·q̇ from each packet's own velocities) then zero torque; the log is
//! flushed when its writer is alive.
//!
//! The injection hooks are this file's own code (a command receiver, a status sink and a log
//! record that panic), handed to the library through its ordinary interfaces: nothing in the
//! shipped binary can trigger them (`cassie_robot::panic_guard`).
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;
use cassie_io::model::NUM_MOTORS;
use cassie_io::{
    CassieOut, CassieUserIn, CommandMsg, ControllerTransport, LinkStats, PacketHeader, Received, RobotTransport, TransportError,
};
use cassie_robot::panic_guard;
use cassie_robot::robot::Logs;
use cassie_robot::run::{LoopSettings, exit_code, run};
use cassie_robot::status::{StatusSink, StatusSlot, StatusThread};
use common::{Options, RATE, damping_at, rig};
use mcap_log::{JsonObject, LogRecord, LoggerSettings, MultiLogger};
use std::sync::atomic::AtomicBool;
use std::time::Duration;

/// Process-wide panic hook and flag: one test at a time.
static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// The robot's end played inside the controller's link: every poll delivers the next packet, and
/// every torque command sent is recorded. `on_poll` runs before each delivery (an injection).
struct Scripted<F: FnMut(u64)> {
    link: cassie_io::MockController,
    sim: cassie_io::MockRobot,
    out: CassieOut,
    seq: u8,
    polls: u64,
    sent: Vec<[f64; NUM_MOTORS]>,
    on_poll: F,
}

impl<F: FnMut(u64)> ControllerTransport for Scripted<F> {
    fn send_user_in(&mut self, u: &CassieUserIn) -> Result<(), TransportError> {
        self.sent.push(u.torque);
        self.link.send_user_in(u)
    }
    fn send_user_in_with_header(&mut self, u: &CassieUserIn, h: PacketHeader) -> Result<(), TransportError> {
        self.sent.push(u.torque);
        self.link.send_user_in_with_header(u, h)
    }
    fn recv_out(&mut self) -> Result<Option<Received<CassieOut>>, TransportError> {
        self.polls += 1;
        (self.on_poll)(self.polls);
        self.seq = self.seq.wrapping_add(1);
        self.sim.send_out_with_header(&self.out, PacketHeader { seq: self.seq, ack: 0 }).unwrap();
        let _ = self.sim.recv_user_in();
        self.link.recv_out()
    }
    fn stats(&self) -> LinkStats {
        self.link.stats()
    }
}

fn settings() -> LoopSettings {
    LoopSettings {
        duration: Some(Duration::from_secs(20)), // a bound only: every case ends by its panic
        shutdown_damping: Duration::from_millis(5),
        shutdown_zero_packets: 10,
        ..LoopSettings::default()
    }
}

/// The torques sent end with damping at the packets' rate, then exactly 10 zero commands.
fn assert_damping_then_zero(sent: &[[f64; NUM_MOTORS]]) {
    let n = sent.len();
    assert!(n > 12, "{n} commands");
    assert!(sent[n - 10..].iter().all(|t| *t == [0.0; NUM_MOTORS]), "10 zero commands last");
    assert_eq!(sent[n - 11], damping_at(RATE), "damping −K_d·q̇ from the packets before the zeros");
}

/// A command receiver that panics on its `at`-th call (inside `Robot::on_packet`).
struct PanicAt {
    calls: u64,
    at: u64,
}
impl cassie_io::CommandReceiver for PanicAt {
    fn recv_command(&mut self) -> Result<Option<CommandMsg>, TransportError> {
        self.calls += 1;
        assert!(self.calls != self.at, "injected panic in the tick");
        Ok(None)
    }
    fn command_stats(&self) -> cassie_io::CommandStats {
        cassie_io::CommandStats::default()
    }
}

fn log_file(tag: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("cassie-control-panic-{tag}-{}.mcap", std::process::id()))
}

/// A log record whose serialisation (on the writer thread) panics.
#[derive(Clone, Copy)]
struct Boom;
impl LogRecord for Boom {
    const TOPIC: &'static str = "/test/boom";
    const SCHEMA_NAME: &'static str = "test.Boom";
    fn json_schema() -> &'static str {
        r#"{"type":"object"}"#
    }
    fn write_json(&self, out: &mut Vec<u8>) {
        JsonObject::new(out).end();
        panic!("injected panic on the log writer thread");
    }
}

fn logs(path: &std::path::Path) -> (Logs, mcap_log::Channel<Boom>) {
    let mut b = MultiLogger::builder(path, LoggerSettings::default()).expect("log");
    let (tick, robot, safety, timing) =
        (b.channel().unwrap(), b.channel().unwrap(), b.channel_with_capacity(64).unwrap(), b.channel_with_capacity(4).unwrap());
    let boom = b.channel_with_capacity(4).unwrap();
    (Logs { tick, robot, safety, timing, logger: b.start().unwrap() }, boom)
}

fn prepared(path: &std::path::Path, service: bool) -> (cassie_robot::robot::Robot, CassieOut, mcap_log::Channel<Boom>) {
    let r = rig(Options { service, ..Options::default() });
    let (l, boom) = logs(path);
    // Rebuild with logging on (the rig's robot has none): same settings, fresh stack.
    let controller = controller::Controller::shipped().unwrap();
    let estimator = estimator::StateEstimator::new(controller.cassie(), estimator::EstimatorSettings::default()).unwrap();
    let cfg = cassie_robot::robot::RobotConfig {
        safety: r.robot.supervisor.settings,
        command: if service {
            cassie_robot::robot::CommandSource::Service(cassie_robot::command::CommandSettings::default())
        } else {
            cassie_robot::robot::CommandSource::Constant([0.0; 3])
        },
        deadline_ns: 400_000,
        offsets: cassie_io::JointOffsets::ZERO,
        out_limits: cassie_io::OutLimits { imu_per_field: true, ..cassie_io::OutLimits::default() },
    };
    (cassie_robot::robot::Robot::new(controller, estimator, cfg, Some(l)), r.out, boom)
}

#[test]
fn a_panic_in_the_tick_damps_zeroes_flushes_the_log_and_exits_3() {
    let _g = LOCK.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    panic_guard::install();
    panic_guard::clear();
    let path = log_file("tick");
    let (mut robot, out, _boom) = prepared(&path, true);
    robot.set_command_receiver(Box::new(PanicAt { calls: 0, at: 300 }));
    let (link, sim) = cassie_io::transport::mock::pair();
    let mut s = Scripted { link, sim, out, seq: 0, polls: 0, sent: Vec::new(), on_poll: |_| {} };
    let stats = run(&mut robot, &mut s, &settings(), &AtomicBool::new(false));
    assert_eq!((stats.ended_by, stats.panicked, exit_code(&stats)), ("panic", true, 3));
    // Packets 1..299 answered by the stack (running from the first: arm on connect), the 300th
    // panicked before its answer; everything after is the untrusted shutdown.
    assert!(s.sent[..299].iter().all(|t| t.iter().any(|x| x.abs() > 1.0)), "standing torques while running");
    assert_eq!(s.sent[299], damping_at(RATE), "the first command after the panic is damping");
    assert_damping_then_zero(&s.sent);
    let ev: Vec<_> = robot.events.since(0).map(|e| e.event).collect();
    assert!(ev.ends_with(&["panic_damping", "panic_zero"]), "{ev:?}");
    // The log was flushed, with the panic's events in it (chunks are stored uncompressed).
    assert_eq!(robot.finish_log().expect("logging"), Ok(0));
    let bytes = std::fs::read(&path).unwrap();
    let has = |s: &str| bytes.windows(s.len()).any(|w| w == s.as_bytes());
    assert!(has("\"event\":\"panic_damping\"") && has("\"event\":\"panic_zero\""));
    std::fs::remove_file(&path).ok();
}

/// A status sink that panics on its `at`-th publication.
struct PanicSink {
    n: u64,
    at: u64,
}
impl StatusSink for PanicSink {
    fn publish(&mut self, _: &cassie_io::StatusMsg) -> bool {
        self.n += 1;
        assert!(self.n != self.at, "injected panic on the status thread");
        true
    }
}

#[test]
fn a_panic_on_the_status_thread_ends_the_loop_the_same_way() {
    let _g = LOCK.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    panic_guard::install();
    panic_guard::clear();
    let path = log_file("status");
    let (mut robot, out, _boom) = prepared(&path, false);
    let slot = StatusSlot::new();
    robot.set_status_slot(slot.clone());
    let thread = StatusThread::spawn_with(|| Ok(PanicSink { n: 0, at: 3 }), slot.clone(), Duration::from_millis(2)).unwrap();
    let (link, sim) = cassie_io::transport::mock::pair();
    let mut s = Scripted { link, sim, out, seq: 0, polls: 0, sent: Vec::new(), on_poll: |_| {} };
    let stats = run(&mut robot, &mut s, &settings(), &AtomicBool::new(false));
    assert_eq!((stats.ended_by, exit_code(&stats)), ("panic", 3));
    // The panic hook flags the panic before the thread has unwound: give it time to finish (on
    // a loaded machine the loop can end first; CI once saw it still running here).
    let t0 = std::time::Instant::now();
    while !thread.is_finished() && t0.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(thread.is_finished(), "the status thread is the one that panicked");
    assert_damping_then_zero(&s.sent);
    // The operators' last status (the slot survives a poisoned lock) says damping, shutdown.
    assert_eq!((slot.load().mode_name(), slot.load().reason_name()), ("damping", "shutdown"));
    assert_eq!(thread.finish(), cassie_robot::status::StatusStats::default());
    assert_eq!(robot.finish_log().expect("logging"), Ok(0), "the log's writer is alive: flushed");
    std::fs::remove_file(&path).ok();
}

#[test]
fn a_panic_on_the_log_writer_thread_ends_the_loop_the_same_way() {
    let _g = LOCK.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    panic_guard::install();
    panic_guard::clear();
    let path = log_file("log");
    let (mut robot, out, boom) = prepared(&path, false);
    let (link, sim) = cassie_io::transport::mock::pair();
    let on_poll = move |k: u64| {
        if k == 200 {
            boom.log(0, &Boom);
        }
    };
    let mut s = Scripted { link, sim, out, seq: 0, polls: 0, sent: Vec::new(), on_poll };
    let stats = run(&mut robot, &mut s, &settings(), &AtomicBool::new(false));
    assert_eq!((stats.ended_by, exit_code(&stats)), ("panic", 3));
    assert!(s.polls > 200);
    assert_damping_then_zero(&s.sent);
    // The writer is gone: finishing reports it instead of claiming a flushed log.
    let fin = robot.finish_log().expect("logging");
    assert!(fin.is_err(), "{fin:?}");
    std::fs::remove_file(&path).ok();
}
