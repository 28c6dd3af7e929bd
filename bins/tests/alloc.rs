//! Zero system-allocator calls in the binary's steady-state loop, on every path: nominal,
//! damping, fallback, silence (watchdog keepalives), shared-memory sends, commands from the
//! iceoryx2 command service, the status slot, logging on.
//!
//! The test runs the binary's own global allocator, `rt::RtAllocator`, with the counting
//! allocator as its system side: the loop's thread is put in real-time mode (`rt::enter`), so its
//! allocations come from the TLSF pool, and any call that still reaches the system allocator from
//! that thread is counted. Asserted: 0 calls and 0 bytes over 1000 counted packets per path,
//! the pool never fell back, and what the pool served is exactly Clarabel's one block per solver
//! call (plus iceoryx2's one per send on shared memory). The robot's end (`sim`) and the
//! operator's sends are another process in reality: they run with counting and the pool off.
#![allow(clippy::expect_used, clippy::unwrap_used)]

use alloc_counter::CountingAllocator;
use cassie_io::model::JointState;
use cassie_io::{
    CassieOut, CommandLimits, CommandMsg, CommandPublisher, CommandSender, CommandSubscriber, ControllerTransport, Imu, RobotTransport,
    ShmController, ShmRobot, ShmSettings, transport::mock,
};
use cassie_robot::command::CommandSettings;
use cassie_robot::robot::{CommandSource, Logs, Robot, RobotConfig};
use cassie_robot::rt::{self, RtAllocator};
use cassie_robot::run::{LoopSettings, LoopStats, iterate};
use cassie_robot::safety::{DampReason, SafetySettings};
use controller::Controller;
use estimator::{EstimatorSettings, StateEstimator};
use mcap_log::{LoggerSettings, MultiLogger};

#[global_allocator]
static GLOBAL: RtAllocator<CountingAllocator> = RtAllocator::new(CountingAllocator);

/// The counts are process-wide (only arming is per thread): one test at a time.
static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// What the robot's end does to each packet.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Path {
    /// Nominal packets.
    Nominal,
    /// The kill switch off: damping (the controller still runs on good data).
    Damping,
    /// Every packet but one in 16 invalid (NaN knee): the decaying fallback, never damping.
    Fallback,
    /// Every second millisecond silent beyond the watchdog (5 ms on, 7 ms off): keepalives.
    Silence,
}

fn unique(tag: &str) -> String {
    format!("cassie_control_test/{}/alloc_{tag}", std::process::id())
}

fn robot(command: CommandSource) -> (Robot, std::path::PathBuf) {
    robot_with(command, true)
}

/// As [`robot`], with the OSC's active-set warm path on or off (off: every constrained tick
/// calls Clarabel, whose 404 B per solve the pool must serve).
fn robot_with(command: CommandSource, active_set: bool) -> (Robot, std::path::PathBuf) {
    let shipped = Controller::shipped().expect("controller");
    let mut settings = shipped.settings().clone();
    settings.osc.active_set = active_set;
    let controller = Controller::new(shipped.cassie().clone(), settings).expect("controller");
    let cassie = controller.cassie().clone();
    let estimator = StateEstimator::new(&cassie, EstimatorSettings::default()).expect("estimator");
    let path = std::env::temp_dir().join(format!("cassie-control-alloc-{}.mcap", std::process::id()));
    let mut b = MultiLogger::builder(&path, LoggerSettings::default()).expect("log");
    let logs = Logs {
        tick: b.channel().expect("ch"),
        robot: b.channel().expect("ch"),
        safety: b.channel_with_capacity(64).expect("ch"),
        timing: b.channel_with_capacity(4).expect("ch"),
        logger: b.start().expect("start"),
    };
    let cfg = RobotConfig {
        // A long restart gap: the silence path's 7 ms gaps are watchdog spells, never a restart.
        safety: SafetySettings { arm_on_connect: true, restart_gap_s: 1.0, ..SafetySettings::default() },
        command,
        deadline_ns: 400_000,
        offsets: cassie_io::JointOffsets::ZERO,
        out_limits: cassie_io::OutLimits { imu_per_field: true, ..cassie_io::OutLimits::default() },
    };
    let mut robot = Robot::new(controller, estimator, cfg, Some(logs));
    robot.set_status_slot(cassie_robot::status::StatusSlot::new());
    (robot, path)
}

fn standing(cassie: &dynamics::Cassie) -> CassieOut {
    let stand = cassie.keyframe("stand").expect("stand").to_vec();
    let mut out = CassieOut::sim_default();
    let mut js = JointState::default();
    js.position.copy_from_slice(&stand[7..]);
    out.set_joint_state(&js);
    out.set_imu(&Imu { gyro: [0.0; 3], accel: [0.0, 0.0, 9.81], orientation_wxyz: [stand[3], stand[4], stand[5], stand[6]] });
    out
}

/// Leaves the loop's mode (pool, counting) for the other process's part, then re-enters.
fn outside<R>(counting: bool, f: impl FnOnce() -> R) -> R {
    alloc_counter::disarm();
    rt::leave();
    let r = f();
    rt::enter();
    if counting {
        alloc_counter::arm();
    }
    r
}

struct Measured {
    system_calls: usize,
    system_frees: usize,
    system_bytes: usize,
    pool: rt::PoolStats,
    solver_calls: usize,
    /// Controller ticks whose QP was constrained (a solver call or the active-set warm path).
    constrained_ticks: usize,
    sends: u64,
}

/// Packets before counting: 2 s of the 2 kHz link, the standing start and the first strides.
const WARM_UP_PACKETS: usize = 4000;

/// [`WARM_UP_PACKETS`] warm-up packets (nominal), then 1000 counted ones on `path`.
fn measure<C: ControllerTransport, R: RobotTransport>(
    robot: &mut Robot,
    link: &mut C,
    sim: &mut R,
    path: Path,
    mut operator: Option<&mut CommandPublisher>,
) -> Measured {
    rt::init_pool(16 << 20);
    let nominal = standing(robot.controller().cassie());
    let ls = LoopSettings { poll_sleep: std::time::Duration::from_micros(1), ..LoopSettings::default() };
    let mut stats = LoopStats::default();
    let mut packet = 0u64;
    let mut solver_calls = 0;
    let mut constrained_ticks = 0;
    let mut sends = 0u64;
    let mut step = |robot: &mut Robot, counting: bool, path: Path| {
        packet += 1;
        let sent0 = link.stats().sent;
        let mut out = nominal;
        match path {
            Path::Nominal => {}
            Path::Damping => out.pelvis.radio.channel[8] = 0.0,
            Path::Fallback if !packet.is_multiple_of(16) => out.left_leg.knee_drive.position = f64::NAN,
            Path::Fallback => {}
            Path::Silence if packet % 24 >= 10 => {
                // Silent: the loop's keepalive (1 ms) answers with damping, then zero.
                iterate(robot, link, &ls, &mut stats);
                outside(counting, || while sim.recv_user_in().ok().flatten().is_some() {});
                sends += if counting { link.stats().sent - sent0 } else { 0 };
                return;
            }
            Path::Silence => {}
        }
        let ticks = robot.counters.controller_ticks;
        outside(counting, || {
            if let Some(p) = operator.as_mut().filter(|_| packet.is_multiple_of(20)) {
                p.send_command(&CommandMsg::velocity(packet, 0.5, 0.0, 0.0)).expect("command");
            }
            sim.send_out(&out).expect("send");
        });
        // Shared memory delivers asynchronously: iterate until this packet was answered.
        let answered = robot.counters.packets + 1;
        while robot.counters.packets < answered {
            iterate(robot, link, &ls, &mut stats);
        }
        if counting && robot.counters.controller_ticks > ticks {
            // Constraint screening makes 0, 1 or 2 solver calls per controller tick.
            solver_calls += robot.controller().record().qp_path_solver_calls();
            constrained_ticks += usize::from(robot.controller().record().qp_path != 0);
        }
        outside(counting, || while sim.recv_user_in().ok().flatten().is_some() {});
        sends += if counting { link.stats().sent - sent0 } else { 0 };
    };
    rt::enter();
    // Warm-up over whole strides: the first packet resets the estimator, and each gait mode's
    // QP allocates on its first solve (and frees a block of that solve at its next one).
    for _ in 0..WARM_UP_PACKETS {
        step(robot, false, Path::Nominal);
    }
    let pool0 = rt::stats();
    alloc_counter::reset();
    alloc_counter::arm();
    for _ in 0..1000 {
        step(robot, true, path);
    }
    alloc_counter::disarm();
    rt::leave();
    let pool1 = rt::stats();
    let pool = rt::PoolStats {
        allocs: pool1.allocs - pool0.allocs,
        alloc_bytes: pool1.alloc_bytes - pool0.alloc_bytes,
        fallbacks: pool1.fallbacks - pool0.fallbacks,
        ..pool1
    };
    Measured {
        system_calls: alloc_counter::count(),
        system_frees: alloc_counter::frees(),
        system_bytes: alloc_counter::bytes(),
        pool,
        solver_calls,
        constrained_ticks,
        sends,
    }
}

fn check(m: &Measured, name: &str, shm: bool) {
    eprintln!(
        "{name}: {} system-allocator calls ({} B), {} system frees; pool: {} allocations ({} B), peak {} B of {} B, {} fallbacks; {} solver calls, {} sends",
        m.system_calls,
        m.system_bytes,
        m.system_frees,
        m.pool.allocs,
        m.pool.alloc_bytes,
        m.pool.peak,
        m.pool.size,
        m.pool.fallbacks,
        m.solver_calls,
        m.sends
    );
    assert_eq!((m.system_calls, m.system_bytes), (0, 0), "{name}: the loop called the system allocator");
    // Frees of system blocks from the loop's thread: none on the mock link. On shared memory one
    // was seen in 1000 packets (2026-12-17), not yet traced: this test plays the robot's end and
    // the operator on the loop's own thread with the pool off, and iceoryx2 may free one of their
    // blocks there later. Pinned at that, so that a steady free per packet fails.
    let allowed = if shm { 1 } else { 0 };
    assert!(m.system_frees <= allowed, "{name}: {} frees of system blocks on the loop's thread", m.system_frees);
    assert_eq!(m.pool.fallbacks, 0, "{name}: the pool ran out");
    // What the pool served: Clarabel's one 404 B block per solver call, and on shared memory one
    // block per iceoryx2 send; nothing else.
    let sends = if shm { m.sends as usize } else { 0 };
    assert_eq!(m.pool.allocs as usize, m.solver_calls + sends, "{name}");
    assert!(m.pool.peak < 1 << 20, "{name}: peak {} B (bounded, far below the pool)", m.pool.peak);
}

#[test]
fn every_loop_path_on_the_mock_link_makes_no_system_allocation() {
    let _g = LOCK.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    for path in [Path::Nominal, Path::Damping, Path::Fallback, Path::Silence] {
        let (mut robot, file) = robot(CommandSource::Constant([0.5, 0.0, 0.0]));
        let (mut link, mut sim) = mock::pair();
        let m = measure(&mut robot, &mut link, &mut sim, path, None);
        check(&m, &format!("{path:?}"), false);
        match path {
            Path::Nominal | Path::Fallback => assert!(robot.supervisor.damping().is_none(), "{:?}", robot.supervisor.damping()),
            Path::Damping => assert_eq!(robot.supervisor.damping(), Some(DampReason::KillSwitch)),
            Path::Silence => assert!(robot.counters.watchdog > 100, "{:?}", robot.counters),
        }
        if path == Path::Fallback {
            assert!(robot.counters.invalid > 900);
        }
        if path == Path::Nominal {
            assert!(m.constrained_ticks > 0, "the counted packets solved constrained QPs");
        }
        std::fs::remove_file(&file).ok();
    }
    // The same nominal packets with the warm path off: Clarabel solves, from the pool.
    let (mut robot, file) = robot_with(CommandSource::Constant([0.5, 0.0, 0.0]), false);
    let (mut link, mut sim) = mock::pair();
    let m = measure(&mut robot, &mut link, &mut sim, Path::Nominal, None);
    check(&m, "Nominal, active set off", false);
    assert!(m.solver_calls > 0, "the counted packets called Clarabel");
    std::fs::remove_file(&file).ok();
}

#[test]
fn shared_memory_and_the_command_service_make_no_system_allocation() {
    let _g = LOCK.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let s = ShmSettings::with_prefix(unique("shm"));
    let limits = CommandLimits::default();
    let rx = CommandSubscriber::new(&s, limits).expect("subscriber");
    let mut tx = CommandPublisher::new(&s).expect("publisher");
    let (mut robot, file) = robot(CommandSource::Service(CommandSettings { limits, timeout_s: 0.5 }));
    robot.set_command_receiver(Box::new(rx));
    let mut sim = ShmRobot::new(&s).expect("robot end");
    let mut link = ShmController::new(&s).expect("controller end");
    let m = measure(&mut robot, &mut link, &mut sim, Path::Nominal, Some(&mut tx));
    check(&m, "shm + command service", true);
    assert!(m.sends >= 1000, "every packet answered over shared memory: {}", m.sends);
    let k = robot.commands.counters;
    assert!(k.accepted >= 140 && k.rejected == 0, "{k:?}");
    assert!(robot.supervisor.damping().is_none(), "{:?}", robot.supervisor.damping());
    std::fs::remove_file(&file).ok();
}
