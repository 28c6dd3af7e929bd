//! Zero heap allocations in the binary's steady-state loop (receive, heel solve, estimator,
//! controller, supervisor, clamp, publish, log, status), besides the one allocation per QP solve inside
//! Clarabel's timers (pinned by the controller's tests): counted with the workspace's counting
//! allocator, armed on this thread only, over 1000 packets through the mock transport. The second
//! test runs the same loop on the command service (iceoryx2 subscriber) with a command every 20
//! packets: receiving commands allocates nothing (the sends, the operator's side, are not counted).
#![allow(clippy::expect_used, clippy::unwrap_used)]

use alloc_counter::CountingAllocator;
use cassie_io::model::JointState;
use cassie_io::{
    CassieOut, CommandLimits, CommandMsg, CommandPublisher, CommandSender, CommandSubscriber, Imu, RobotTransport, ShmSettings,
    transport::mock,
};
use cassie_robot::command::CommandSettings;
use cassie_robot::robot::{CommandSource, Logs, Robot, RobotConfig};
use cassie_robot::run::{LoopSettings, LoopStats, iterate};
use cassie_robot::safety::SafetySettings;
use controller::Controller;
use estimator::{EstimatorSettings, StateEstimator};
use mcap_log::{LoggerSettings, MultiLogger};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

/// The counts are process-wide (only arming is per thread): one test at a time.
static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());

#[test]
fn steady_state_loop_allocates_only_in_clarabel() {
    let _g = LOCK.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    measure(CommandSource::Constant([0.5, 0.0, 0.0]), None);
}

#[test]
fn steady_state_loop_on_the_command_service_allocates_only_in_clarabel() {
    let _g = LOCK.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let s = ShmSettings::with_prefix(format!("cassie_control_test/{}/alloc_cmd", std::process::id()));
    let limits = CommandLimits::default();
    let rx = CommandSubscriber::new(&s, limits).expect("subscriber");
    let tx = CommandPublisher::new(&s).expect("publisher");
    let robot = measure(CommandSource::Service(CommandSettings { limits, timeout_s: 0.5 }), Some((rx, tx)));
    let k = robot.commands.counters;
    assert!(k.accepted >= 150 && k.rejected == 0, "{k:?}");
}

/// Runs 2000 warm-up and 1000 counted packets; returns the robot for further checks.
fn measure(command: CommandSource, commands: Option<(CommandSubscriber, CommandPublisher)>) -> Robot {
    let controller = Controller::shipped().expect("controller");
    let cassie = controller.cassie().clone();
    let stand = cassie.keyframe("stand").expect("stand").to_vec();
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
        safety: SafetySettings { arm_on_connect: true, ..SafetySettings::default() },
        command,
        deadline_ns: 400_000,
        offsets: cassie_io::JointOffsets::ZERO,
        out_limits: cassie_io::OutLimits { imu_per_field: true, ..cassie_io::OutLimits::default() },
    };
    let mut robot = Robot::new(controller, estimator, cfg, Some(logs));
    // The status for operators is updated after every packet (its publisher thread is not needed:
    // the loop's part is the store into the slot).
    let status = cassie_robot::status::StatusSlot::new();
    robot.set_status_slot(status.clone());
    let mut publisher = None;
    if let Some((rx, tx)) = commands {
        robot.set_command_receiver(Box::new(rx));
        publisher = Some(tx);
    }
    let mut packet = 0u64;
    let (mut link, mut sim) = mock::pair();
    let mut out = CassieOut::sim_default();
    let mut js = JointState::default();
    js.position.copy_from_slice(&stand[7..]);
    out.set_joint_state(&js);
    out.set_imu(&Imu { gyro: [0.0; 3], accel: [0.0, 0.0, 9.81], orientation_wxyz: [stand[3], stand[4], stand[5], stand[6]] });
    let ls = LoopSettings::default();
    let mut stats = LoopStats::default();
    let mut step = |robot: &mut Robot, stats: &mut LoopStats, counting: bool| {
        packet += 1;
        if let Some(p) = publisher.as_mut().filter(|_| packet.is_multiple_of(20)) {
            // The operator's send (another process in reality): not counted.
            alloc_counter::disarm();
            p.send_command(&CommandMsg::velocity(packet, 0.5, 0.0, 0.0)).expect("command");
            if counting {
                alloc_counter::arm();
            }
        }
        sim.send_out(&out).expect("send");
        iterate(robot, &mut link, &ls, stats);
        let _ = sim.recv_user_in();
    };
    // Warm-up over a whole stride (2 kHz packets): the first packet resets the estimator, and
    // each gait mode's QP allocates on its first solve.
    for _ in 0..2000 {
        step(&mut robot, &mut stats, false);
    }
    let ticks0 = robot.counters.controller_ticks;
    let mut odd = Vec::with_capacity(1000);
    alloc_counter::reset();
    alloc_counter::arm();
    let mut solver_calls = 0;
    for k in 0..1000 {
        let (c0, t0) = (alloc_counter::count(), robot.counters.controller_ticks);
        step(&mut robot, &mut stats, true);
        let (c1, t1) = (alloc_counter::count(), robot.counters.controller_ticks);
        // Constraint screening makes 0, 1 or 2 solver calls per controller tick.
        let calls = if t1 > t0 { robot.controller().record().qp_path_solver_calls() } else { 0 };
        solver_calls += calls;
        if c1 - c0 != calls {
            odd.push((k, c1 - c0, calls));
        }
    }
    alloc_counter::disarm();
    eprintln!("packets whose allocations differ from their QP solver calls: {odd:?}");
    let n = alloc_counter::count();
    let ticks = robot.counters.controller_ticks - ticks0;
    eprintln!("{n} allocations, {solver_calls} QP solver calls, {ticks} controller ticks, 1000 packets");
    assert_eq!(robot.counters.packets, 3000);
    assert!(ticks >= 490, "controller ticks {ticks}");
    assert!(
        odd.is_empty() && n == solver_calls,
        "{n} allocations over 1000 packets, {ticks} controller ticks and {solver_calls} QP solver calls (allowed: one per solver call)"
    );
    assert!(robot.supervisor.damping().is_none(), "{:?}", robot.supervisor.damping());
    assert_eq!((status.load().packets, status.load().mode_name()), (3000, "running"), "the slot was updated in the counted loop");
    std::fs::remove_file(&path).ok();
    robot
}
