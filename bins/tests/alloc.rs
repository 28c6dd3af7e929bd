//! Zero heap allocations in the binary's steady-state loop (receive, heel solve, estimator,
//! controller, supervisor, clamp, publish, log), besides the one allocation per QP solve inside
//! Clarabel's timers (pinned by the controller's tests): counted with the workspace's counting
//! allocator, armed on this thread only, over 1000 packets through the mock transport.
#![allow(clippy::expect_used, clippy::unwrap_used)]

use alloc_counter::CountingAllocator;
use cassie_io::model::JointState;
use cassie_io::{CassieOut, Imu, RobotTransport, transport::mock};
use cassie_robot::robot::{CommandSource, Logs, Robot, RobotConfig};
use cassie_robot::run::{LoopSettings, LoopStats, iterate};
use cassie_robot::safety::SafetySettings;
use controller::Controller;
use estimator::{EstimatorSettings, StateEstimator};
use mcap_log::{LoggerSettings, MultiLogger};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn steady_state_loop_allocates_only_in_clarabel() {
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
        command: CommandSource::Constant([0.5, 0.0, 0.0]),
        deadline_ns: 400_000,
    };
    let mut robot = Robot::new(controller, estimator, cfg, Some(logs));
    let (mut link, mut sim) = mock::pair();
    let mut out = CassieOut::sim_default();
    let mut js = JointState::default();
    js.position.copy_from_slice(&stand[7..]);
    out.set_joint_state(&js);
    out.set_imu(&Imu { gyro: [0.0; 3], accel: [0.0, 0.0, 9.81], orientation_wxyz: [stand[3], stand[4], stand[5], stand[6]] });
    let ls = LoopSettings::default();
    let mut stats = LoopStats::default();
    let mut step = |robot: &mut Robot, stats: &mut LoopStats| {
        sim.send_out(&out).expect("send");
        iterate(robot, &mut link, &ls, stats);
        let _ = sim.recv_user_in();
    };
    // Warm-up over a whole stride (2 kHz packets): the first packet resets the estimator, and
    // each gait mode's QP allocates on its first solve.
    for _ in 0..2000 {
        step(&mut robot, &mut stats);
    }
    let ticks0 = robot.counters.controller_ticks;
    let mut odd = Vec::with_capacity(1000);
    alloc_counter::reset();
    alloc_counter::arm();
    let mut solver_calls = 0;
    for k in 0..1000 {
        let (c0, t0) = (alloc_counter::count(), robot.counters.controller_ticks);
        step(&mut robot, &mut stats);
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
    assert_eq!(robot.counters.packets, 3000);
    assert!(ticks >= 490, "controller ticks {ticks}");
    assert!(
        odd.is_empty() && n == solver_calls,
        "{n} allocations over 1000 packets, {ticks} controller ticks and {solver_calls} QP solver calls (allowed: one per solver call)"
    );
    assert!(robot.supervisor.damping().is_none(), "{:?}", robot.supervisor.damping());
    drop(robot);
    std::fs::remove_file(&path).ok();
}
