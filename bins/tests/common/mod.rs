//! A scripted robot behind the mock transport, on packet time: every packet advances a synthetic
//! clock by 0.5 ms and is answered by `run::poll_once` at that time; silences advance the clock
//! through `run::keepalive` every 1 ms. No sleeps, no wall clock.
#![allow(dead_code, missing_docs, clippy::unwrap_used, clippy::expect_used)]

use cassie_io::model::{JointState, MOTOR_JOINT, NUM_MOTORS, torque_limit};
use cassie_io::transport::command::{MockCommandSender, mock_pair};
use cassie_io::{CassieOut, CommandLimits, Imu, OutLimits, PacketHeader, RobotTransport, transport::mock};
use cassie_robot::command::CommandSettings;
use cassie_robot::records::RobotTick;
use cassie_robot::robot::{CommandSource, Robot, RobotConfig};
use cassie_robot::run::{LoopStats, keepalive, poll_once};
use cassie_robot::safety::{DampReason, Mode, RearmSource, SafetySettings};
use controller::{Controller, ControllerSettings};
use estimator::{EstimatorSettings, StateEstimator};
use std::time::{Duration, Instant};

pub const PACKET: Duration = Duration::from_micros(500);

/// Joint rate of every motor joint in the scripted packets (rad/s): damping is then −5 × this.
pub const RATE: f64 = 0.3;

pub struct Rig {
    pub robot: Robot,
    pub link: mock::MockController,
    pub sim: mock::MockRobot,
    /// The nominal packet (standing, every motor joint at `RATE`).
    pub out: CassieOut,
    pub seq: u8,
    pub now: Instant,
    pub stats: LoopStats,
    pub tx: Option<MockCommandSender>,
    pub cmd_seq: u64,
    mark: u64,
}

pub struct Options {
    pub safety: SafetySettings,
    pub controller: ControllerSettings,
    pub estimator: EstimatorSettings,
    pub service: bool,
    /// The constant command (without the service).
    pub command: [f64; 3],
}

impl Default for Options {
    fn default() -> Self {
        Self {
            safety: SafetySettings { arm_on_connect: true, ..SafetySettings::default() },
            controller: Controller::shipped().expect("controller").settings().clone(),
            estimator: EstimatorSettings::default(),
            service: false,
            command: [0.0; 3],
        }
    }
}

pub fn rig(o: Options) -> Rig {
    let controller = Controller::new(dynamics::Cassie::shipped().expect("model"), o.controller).expect("controller");
    let cassie = controller.cassie().clone();
    let stand = cassie.keyframe("stand").expect("stand").to_vec();
    let estimator = StateEstimator::new(&cassie, o.estimator).expect("estimator");
    let limits = CommandLimits::default();
    let (command, safety) = if o.service {
        (
            CommandSource::Service(CommandSettings { limits, timeout_s: 0.5 }),
            SafetySettings { rearm_source: RearmSource::Command, ..o.safety },
        )
    } else {
        (CommandSource::Constant(o.command), o.safety)
    };
    let out_limits = OutLimits { imu_per_field: true, ..OutLimits::default() };
    let cfg = RobotConfig { safety, command, deadline_ns: 400_000, offsets: cassie_io::JointOffsets::ZERO, out_limits };
    let mut robot = Robot::new(controller, estimator, cfg, None);
    let mut tx = None;
    if o.service {
        let (t, rx) = mock_pair(limits);
        robot.set_command_receiver(Box::new(rx));
        tx = Some(t);
    }
    let (mut link, sim) = mock::pair();
    link.set_limits(out_limits);
    let mut out = CassieOut::sim_default();
    let mut js = JointState::default();
    js.position.copy_from_slice(&stand[7..]);
    for &j in &MOTOR_JOINT {
        js.velocity[j] = RATE;
    }
    out.set_joint_state(&js);
    out.set_imu(&Imu { gyro: [0.0; 3], accel: [0.0, 0.0, 9.81], orientation_wxyz: [stand[3], stand[4], stand[5], stand[6]] });
    Rig { robot, link, sim, out, seq: 0, now: Instant::now(), stats: LoopStats::default(), tx, cmd_seq: 100, mark: 0 }
}

/// −K_d·q̇ at `rate` on every motor, capped at 100 N·m and clamped at the joint-side limits.
pub fn damping_at(rate: f64) -> [f64; NUM_MOTORS] {
    std::array::from_fn(|i| (-5.0 * rate).clamp(-100.0, 100.0).clamp(-torque_limit(i), torque_limit(i)))
}

pub fn within_limits(tau: &[f64; NUM_MOTORS]) -> bool {
    tau.iter().enumerate().all(|(i, t)| t.is_finite() && t.abs() <= torque_limit(i) + 1e-12)
}

impl Rig {
    /// One packet: `edit` applied to a copy of the nominal packet, sent with the next sequence
    /// number (`seq_step` ahead: 1 in order, 0 repeated, > 1 a gap, 255 one back), answered at
    /// the clock + 0.5 ms. Returns the torques received by the robot's end.
    pub fn packet_seq(&mut self, seq_step: u8, edit: impl FnOnce(&mut CassieOut)) -> [f64; NUM_MOTORS] {
        let mut o = self.out;
        edit(&mut o);
        self.seq = self.seq.wrapping_add(seq_step);
        self.now += PACKET;
        self.sim.send_out_with_header(&o, PacketHeader { seq: self.seq, ack: 0 }).unwrap();
        assert!(poll_once(&mut self.robot, &mut self.link, self.now, false, &mut self.stats), "the packet was answered");
        let u = self.sim.recv_user_in().unwrap().expect("an answer").msg;
        assert!(within_limits(&u.torque), "{:?}", u.torque);
        u.torque
    }

    pub fn packet_with(&mut self, edit: impl FnOnce(&mut CassieOut)) -> [f64; NUM_MOTORS] {
        self.packet_seq(1, edit)
    }

    pub fn packet(&mut self) -> [f64; NUM_MOTORS] {
        self.packet_with(|_| {})
    }

    pub fn packets(&mut self, n: usize) -> [f64; NUM_MOTORS] {
        let mut tau = [0.0; NUM_MOTORS];
        for _ in 0..n {
            tau = self.packet();
        }
        tau
    }

    /// `ms` milliseconds without a packet: one keepalive per ms. Returns the commands sent.
    pub fn silence(&mut self, ms: usize) -> Vec<[f64; NUM_MOTORS]> {
        let mut sent = Vec::new();
        for _ in 0..ms {
            self.now += 2 * PACKET;
            keepalive(&mut self.robot, &mut self.link, self.now, &mut self.stats);
            if let Some(u) = self.sim.recv_user_in().unwrap() {
                assert!(within_limits(&u.msg.torque));
                sent.push(u.msg.torque);
            }
        }
        sent
    }

    /// SA off for one packet, then on: the radio's re-arm edge. Returns the torques of the second.
    pub fn radio_rearm(&mut self) -> [f64; NUM_MOTORS] {
        self.packet_with(|o| o.pelvis.radio.channel[8] = 0.0);
        self.packet()
    }

    pub fn send_command(&mut self, c: impl Fn(u64) -> cassie_io::CommandMsg) {
        use cassie_io::CommandSender;
        self.cmd_seq += 1;
        self.tx.as_mut().expect("service rig").send_command(&c(self.cmd_seq)).unwrap();
    }

    pub fn last(&self) -> RobotTick {
        self.robot.last_tick()
    }

    pub fn mode(&self) -> (Mode, Option<DampReason>) {
        (mode_of(self.last().mode), self.robot.supervisor.damping())
    }

    /// The safety events (name, reason) logged since the last call.
    pub fn events(&mut self) -> Vec<(&'static str, &'static str)> {
        let e: Vec<_> = self.robot.events.since(self.mark).map(|e| (e.event, e.reason)).collect();
        self.mark = self.robot.events.total;
        e
    }

    /// Warm-up: 0.2 s of nominal packets; asserts running.
    pub fn running(mut self) -> Self {
        let tau = self.packets(400);
        assert_eq!(self.mode(), (Mode::Running, None));
        assert!(tau.iter().any(|t| t.abs() > 1.0), "standing needs torque: {tau:?}");
        self.events();
        self
    }
}

pub fn mode_of(m: u8) -> Mode {
    match m {
        0 => Mode::Running,
        1 => Mode::Fallback,
        _ => Mode::Damping,
    }
}
