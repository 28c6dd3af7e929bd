//! The robot stack on the command service, in process (mock robot link, mock command queue):
//! latched velocity, rejected commands never applied, a peer restart latched until a re-arm
//! command, a damp request, the timeout to zero, and joint offsets reaching the estimator.
#![allow(clippy::expect_used, clippy::unwrap_used)]

use cassie_io::model::JointState;
use cassie_io::transport::command::{MockCommandSender, mock_pair};
use cassie_io::{CassieOut, CommandLimits, CommandMsg, CommandSender, Imu, JointOffsets, PacketHeader, RobotTransport, transport::mock};
use cassie_robot::command::CommandSettings;
use cassie_robot::robot::{CommandSource, Robot, RobotConfig};
use cassie_robot::run::{LoopSettings, LoopStats, iterate};
use cassie_robot::safety::{DampReason, RearmSource, SafetySettings};
use controller::Controller;
use estimator::{EstimatorSettings, StateEstimator};

struct Rig {
    robot: Robot,
    link: mock::MockController,
    sim: mock::MockRobot,
    out: CassieOut,
    seq: u8,
    tx: MockCommandSender,
    cmd_seq: u64,
    stats: LoopStats,
}

fn rig(timeout_s: f64, offsets: JointOffsets) -> Rig {
    let controller = Controller::shipped().expect("controller");
    let cassie = controller.cassie().clone();
    let stand = cassie.keyframe("stand").expect("stand").to_vec();
    let estimator = StateEstimator::new(&cassie, EstimatorSettings::default()).expect("estimator");
    let limits = CommandLimits::default();
    let cfg = RobotConfig {
        safety: SafetySettings { arm_on_connect: true, rearm_source: RearmSource::Command, ..SafetySettings::default() },
        command: CommandSource::Service(CommandSettings { limits, timeout_s }),
        deadline_ns: 400_000,
        offsets,
        out_limits: cassie_io::OutLimits { imu_per_field: true, ..cassie_io::OutLimits::default() },
    };
    let mut robot = Robot::new(controller, estimator, cfg, None);
    let (tx, rx) = mock_pair(limits);
    robot.set_command_receiver(Box::new(rx));
    let (link, sim) = mock::pair();
    let mut out = CassieOut::sim_default();
    let mut js = JointState::default();
    js.position.copy_from_slice(&stand[7..]);
    out.set_joint_state_with_offsets(&js, &offsets);
    out.set_imu(&Imu { gyro: [0.0; 3], accel: [0.0, 0.0, 9.81], orientation_wxyz: [stand[3], stand[4], stand[5], stand[6]] });
    Rig { robot, link, sim, out, seq: 0, tx, cmd_seq: 100, stats: LoopStats::default() }
}

impl Rig {
    fn packets(&mut self, n: usize) {
        let ls = LoopSettings::default();
        for _ in 0..n {
            self.seq = self.seq.wrapping_add(1);
            self.sim.send_out_with_header(&self.out, PacketHeader { seq: self.seq, ack: 0 }).unwrap();
            iterate(&mut self.robot, &mut self.link, &ls, &mut self.stats);
            let _ = self.sim.recv_user_in();
        }
    }
    fn send(&mut self, c: impl Fn(u64) -> CommandMsg) {
        self.cmd_seq += 1;
        self.tx.send_command(&c(self.cmd_seq)).unwrap();
    }
}

#[test]
fn restart_latches_until_a_rearm_command_and_invalid_commands_are_never_applied() {
    let mut r = rig(0.5, JointOffsets::ZERO);
    r.send(|s| CommandMsg::velocity(s, 1.0, 0.0, 0.0));
    r.packets(200);
    assert!(r.robot.supervisor.damping().is_none(), "{:?}", r.robot.supervisor.damping());
    assert_eq!(r.robot.command(), [1.0, 0.0, 0.0]);
    // Invalid commands: rejected, counted, the latched command stays.
    r.send(|s| CommandMsg::velocity(s, f64::NAN, 0.0, 0.0));
    r.send(|s| CommandMsg::velocity(s, 1.0, 0.0, 3.0));
    r.tx.send_command(&CommandMsg::velocity(50, 0.2, 0.0, 0.0)).unwrap(); // stale sequence number
    r.packets(10);
    assert_eq!(r.robot.command(), [1.0, 0.0, 0.0]);
    let k = r.robot.commands.counters;
    assert_eq!((k.accepted, k.rejected, k.stale), (1, 3, 1));
    // The robot restarts (its sequence jumps by 60): latched.
    r.seq = r.seq.wrapping_add(60);
    r.packets(1);
    assert_eq!(r.robot.supervisor.damping(), Some(DampReason::PeerRestart));
    for _ in 0..20 {
        r.send(|s| CommandMsg::velocity(s, 1.0, 0.0, 0.0));
        r.packets(20);
        assert_eq!(r.robot.supervisor.damping(), Some(DampReason::PeerRestart), "velocity commands do not re-arm");
    }
    r.send(|s| CommandMsg::velocity(s, 1.0, 0.0, 0.0).with_rearm());
    r.packets(1);
    assert!(r.robot.supervisor.damping().is_none(), "re-armed by the command");
    assert_eq!(r.robot.commands.counters.rearm_requests, 1);
    // A damp request latches; the held request does not re-arm.
    r.send(|s| CommandMsg::velocity(s, 1.0, 0.0, 0.0).with_damp());
    r.packets(1);
    assert_eq!(r.robot.supervisor.damping(), Some(DampReason::OperatorDamp));
    r.send(|s| CommandMsg::velocity(s, 1.0, 0.0, 0.0).with_rearm());
    r.packets(5);
    assert_eq!(r.robot.supervisor.damping(), Some(DampReason::OperatorDamp), "no release after the damp latch");
}

#[test]
fn without_commands_the_velocity_goes_to_zero_after_the_timeout() {
    let mut r = rig(0.2, JointOffsets::ZERO);
    r.send(|s| CommandMsg::velocity(s, 1.0, 0.0, 0.0));
    r.packets(5);
    assert_eq!(r.robot.command(), [1.0, 0.0, 0.0]);
    std::thread::sleep(std::time::Duration::from_millis(300)); // longer than the 200 ms timeout
    r.packets(1);
    assert_eq!(r.robot.command(), [0.0; 3]);
    assert_eq!(r.robot.commands.counters.timeouts, 1);
    r.send(|s| CommandMsg::velocity(s, 0.5, 0.0, 0.0));
    r.packets(1);
    assert_eq!(r.robot.command(), [0.5, 0.0, 0.0]);
}

#[test]
fn joint_offsets_reach_the_estimator() {
    // Encoders read the stand pose minus the offsets; with the offsets the estimator sees the
    // stand pose itself (feet on the ground, no fall), without them it would not.
    let mut off = [0.0; 16];
    off[3] = 0.1; // left knee
    off[11] = -0.1; // right knee
    let offsets = JointOffsets::new(&off).unwrap();
    let mut with = rig(0.5, offsets);
    with.send(|s| CommandMsg::velocity(s, 0.0, 0.0, 0.0));
    with.packets(400);
    assert!(with.robot.supervisor.damping().is_none(), "{:?}", with.robot.supervisor.damping());
    let controller = Controller::shipped().expect("controller");
    let stand = controller.cassie().keyframe("stand").expect("stand").to_vec();
    let est = with.robot.estimate().expect("estimate");
    assert!((est.q[7 + 3] - stand[7 + 3]).abs() < 1e-6, "left knee {} vs stand {}", est.q[10], stand[10]);
    assert!((est.q[7 + 11] - stand[7 + 11]).abs() < 1e-6, "right knee");
    let mut without = rig(0.5, JointOffsets::ZERO);
    without.out = with.out; // the same miscalibrated encoders, no correction
    without.packets(400);
    let est0 = without.robot.estimate().expect("estimate");
    assert!((est0.q[7 + 3] - (stand[7 + 3] - 0.1)).abs() < 1e-6, "uncorrected: off by the offset");
}

#[test]
fn the_status_slot_follows_the_supervisor_and_the_publisher_thread_delivers_it() {
    use cassie_io::status::{FLAG_COMMAND_SERVICE, FLAG_FINAL, FLAG_GOOD};
    use cassie_io::{ShmSettings, StatusSubscriber};
    use cassie_robot::status::{StatusSlot, StatusThread};
    use std::time::{Duration, Instant};

    let mut r = rig(0.5, JointOffsets::ZERO);
    let slot = StatusSlot::new();
    r.robot.set_status_slot(slot.clone());
    let settings = ShmSettings::with_prefix(format!("cassie_control_test/{}/status", std::process::id()));
    let mut sub = StatusSubscriber::new(&settings).unwrap();
    let thread = StatusThread::spawn(&settings, slot.clone(), Duration::from_millis(5)).unwrap();
    let newest = |sub: &mut StatusSubscriber, pred: &dyn Fn(&cassie_io::StatusMsg) -> bool| {
        let end = Instant::now() + Duration::from_secs(3);
        loop {
            if let Some(s) = sub.latest().unwrap()
                && pred(&s)
            {
                return s;
            }
            assert!(Instant::now() < end, "no matching status published");
            std::thread::sleep(Duration::from_millis(1));
        }
    };

    r.send(|s| CommandMsg::velocity(s, 0.8, 0.1, 0.0));
    r.packets(200);
    let s = slot.load();
    assert_eq!((s.mode_name(), s.reason_name()), ("running", ""));
    assert_eq!(s.command, [0.8, 0.1, 0.0]);
    assert_eq!((s.packets, s.controller_ticks, s.commands_accepted), (200, r.robot.counters.controller_ticks, 1));
    assert!(s.has(FLAG_COMMAND_SERVICE | FLAG_GOOD), "{s:?}");
    assert!((s.t - r.robot.time()).abs() < 1e-12);
    let p = newest(&mut sub, &|m| m.packets == 200);
    assert!(p.seq >= 1 && p.mode_name() == "running", "{p:?}");

    r.send(|s| CommandMsg::velocity(s, 0.8, 0.1, 0.0).with_damp());
    r.packets(10);
    assert_eq!((slot.load().mode_name(), slot.load().reason_name()), ("damping", "operator_damp"));
    newest(&mut sub, &|m| m.reason_name() == "operator_damp" && m.packets == 210);

    slot.mark_final();
    let stats = thread.finish();
    let last = newest(&mut sub, &|m| m.has(FLAG_FINAL));
    assert_eq!((last.packets, last.reason_name(), last.seq), (210, "operator_damp", stats.published + stats.errors));
    assert_eq!(stats.errors, 0);
}
