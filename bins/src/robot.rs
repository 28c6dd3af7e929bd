//! One robot-out packet in, one user-in out: heel solve, IMU per field ([`crate::imu`]),
//! estimator (2 kHz), controller (1 kHz), supervisor, clamp. Allocation-free after the first
//! packet (the estimator reset allocates a kinematics scratch once), besides Clarabel's one
//! allocation per QP solve, which the binary serves from its real-time pool ([`crate::rt`]).

use crate::command::{CommandLatch, CommandReject, CommandSettings, TimeoutChange};
use crate::heel::HeelSolver;
use crate::imu::{FieldCounts, IMU_BAD_LIMIT, ImuGuard};
use crate::records::{EventRing, RobotTick, SafetyEvent, Timing};
use crate::safety::{DampReason, Mode, PacketFacts, Supervisor, clamp_torques, damping_torques};
use crate::status::StatusSlot;
use crate::timing::Histogram;
use cassie_io::model::{MEASURED, MOTOR_JOINT, NUM_MOTORS};
use cassie_io::status::{FLAG_COMMAND_REJECTED, FLAG_COMMAND_SERVICE, FLAG_CONTACT_LEFT, FLAG_CONTACT_RIGHT, FLAG_GOOD};
use cassie_io::transport::command::COMMAND_QUEUE;
use cassie_io::{CassieOut, CassieUserIn, CommandReceiver, DecodeError, SeqStatus, StatusMsg, TransportError, validate_imu};
use controller::Controller;
use dynamics::{Data, forward_kinematics, point_position};
use estimator::{EstimatorOutput, EstimatorStatus, SensorSample, StateEstimator};
use nalgebra::Vector3;
use std::time::Instant;

/// Packet period (s).
pub const PACKET_DT: f64 = 0.0005;
/// Controller period (s).
pub const CONTROL_DT: f64 = 0.001;

mod types;
pub use types::{CommandSource, Counters, Incoming, Logs, RobotConfig};

/// The robot-side control stack.
pub struct Robot {
    controller: Controller,
    estimator: StateEstimator,
    heel: HeelSolver,
    /// The supervisor.
    pub supervisor: Supervisor,
    cfg: RobotConfig,
    t: f64,
    started: bool,
    initialized: bool,
    t_ctrl: f64,
    ctrl_tau: [f64; NUM_MOTORS],
    motor_velocity: [f64; NUM_MOTORS],
    est: Option<EstimatorOutput>,
    last_fresh: Option<Instant>,
    last_event: (Mode, Option<DampReason>),
    command: [f64; 3],
    /// The command-service latch (used with [`CommandSource::Service`]).
    pub commands: CommandLatch,
    command_rx: Option<Box<dyn CommandReceiver>>,
    /// Latency histogram.
    pub histogram: Histogram,
    /// Counters.
    pub counters: Counters,
    logs: Option<Logs>,
    t0: Instant,
    last_record: RobotTick,
    /// Field of the last invalid packet ("" if none).
    pub last_invalid: &'static str,
    status: Option<StatusSlot>,
    status_msg: StatusMsg,
    imu: ImuGuard,
    /// Bad fields by name: invalid packets' fields and repaired IMU fields.
    pub bad_fields: FieldCounts,
    /// The last safety events, in memory.
    pub events: EventRing,
    /// The controller refused the last tick's velocity command.
    controller_rejects: bool,
}

/// Packets between refreshes of the status's latency quantiles (a pass over the histogram).
const STATUS_LATENCY_EVERY: u64 = 200;

fn seq_name(s: SeqStatus) -> &'static str {
    match s {
        SeqStatus::First => "first",
        SeqStatus::InOrder => "in_order",
        SeqStatus::Gap { .. } => "gap",
        SeqStatus::Repeated => "repeated",
        SeqStatus::Stale => "stale",
    }
}

impl Robot {
    /// Builds the stack (allocates).
    pub fn new(controller: Controller, estimator: StateEstimator, cfg: RobotConfig, logs: Option<Logs>) -> Self {
        let heel = HeelSolver::new(controller.cassie());
        let ekf = &estimator.settings().ekf;
        let imu = ImuGuard::new(&cfg.out_limits, ekf.max_gyro, ekf.max_accel, IMU_BAD_LIMIT);
        Self {
            controller,
            estimator,
            heel,
            supervisor: Supervisor::new(cfg.safety),
            cfg,
            t: 0.0,
            started: false,
            initialized: false,
            t_ctrl: f64::NEG_INFINITY,
            ctrl_tau: [0.0; NUM_MOTORS],
            motor_velocity: [0.0; NUM_MOTORS],
            est: None,
            last_fresh: None,
            last_event: (Mode::Damping, Some(DampReason::NotArmed)),
            command: [0.0; 3],
            commands: CommandLatch::new(match cfg.command {
                CommandSource::Service(s) => s,
                _ => CommandSettings::default(),
            }),
            command_rx: None,
            histogram: Histogram::new(cfg.deadline_ns),
            counters: Counters::default(),
            logs,
            t0: Instant::now(),
            last_record: RobotTick::EMPTY,
            last_invalid: "",
            status: None,
            status_msg: StatusMsg::default(),
            imu,
            bad_fields: FieldCounts::default(),
            events: EventRing::default(),
            controller_rejects: false,
        }
    }

    fn log_ns(&self) -> u64 {
        self.t0.elapsed().as_nanos() as u64
    }

    /// Logs a safety event.
    pub fn event(&mut self, event: &'static str, reason: Option<DampReason>) {
        self.event_str(event, reason.map_or("", DampReason::as_str));
    }

    /// Logs a safety event with a free-form (static) reason, e.g. a command field name.
    fn event_str(&mut self, event: &'static str, reason: &'static str) {
        let e = SafetyEvent { t: self.t, event, reason };
        self.events.push(e);
        if let Some(l) = &self.logs {
            l.safety.log(self.log_ns(), &e);
        }
    }

    /// Where the status for operators goes: updated after every packet (see [`crate::status`]).
    pub fn set_status_slot(&mut self, slot: StatusSlot) {
        self.status = Some(slot);
    }

    /// Refreshes the status from the supervisor without a packet (e.g. when the shutdown starts).
    pub fn refresh_status(&mut self) {
        let mode = if self.supervisor.damping().is_some() { Mode::Damping } else { self.last_event.0 };
        self.update_status(mode, self.supervisor.damping(), false);
    }

    /// Refreshes the status (damping `reason`, if damping) and stores it in the slot.
    fn update_status(&mut self, mode: Mode, reason: Option<DampReason>, good: bool) {
        let s = &mut self.status_msg;
        s.t = self.t;
        s.mode = mode as u32;
        s.reason = if mode == Mode::Damping { reason.map_or(0, |r| r as u32) } else { 0 };
        s.command = self.command;
        s.packets = self.counters.packets;
        s.bad = self.counters.bad;
        s.watchdog = self.counters.watchdog;
        s.controller_ticks = self.counters.controller_ticks;
        s.qp_fallback = self.counters.qp_fallback;
        s.commands_accepted = self.commands.counters.accepted;
        s.commands_rejected = self.commands.counters.rejected;
        if self.histogram.n.is_multiple_of(STATUS_LATENCY_EVERY) {
            let h = self.histogram.summary();
            s.latency_median_us = h.median_us;
            s.latency_p999_us = h.p999_us;
            s.deadline_misses = h.deadline_misses;
        }
        let contacts = self.est.map_or([false; 2], |e| e.contacts);
        let flag = |on: bool, f: u64| if on { f } else { 0 };
        s.flags = flag(matches!(self.cfg.command, CommandSource::Service(_)), FLAG_COMMAND_SERVICE)
            | flag(contacts[0], FLAG_CONTACT_LEFT)
            | flag(contacts[1], FLAG_CONTACT_RIGHT)
            | flag(good, FLAG_GOOD)
            | flag(self.commands.last_was_rejected() || self.controller_rejects, FLAG_COMMAND_REJECTED);
        if let Some(slot) = &self.status {
            slot.store(s);
        }
    }

    /// Where commands come from with [`CommandSource::Service`] (set-up; allocates the box once).
    pub fn set_command_receiver(&mut self, rx: Box<dyn CommandReceiver>) {
        self.command_rx = Some(rx);
    }

    /// Drains the command receiver (at most its queue depth per packet): accepted commands are
    /// latched and their requests passed to the supervisor; rejected ones counted and logged.
    fn poll_commands(&mut self, t_in: Instant) {
        let Some(mut rx) = self.command_rx.take() else { return };
        let now_s = t_in.saturating_duration_since(self.t0).as_secs_f64();
        for _ in 0..COMMAND_QUEUE {
            match rx.recv_command() {
                Ok(None) => break,
                Ok(Some(c)) => match self.commands.on_command(&c, now_s) {
                    Ok(c) => {
                        self.supervisor.on_command(c.rearm(), c.damp());
                        if c.rearm() {
                            self.event_str("command_rearm_request", "");
                        }
                        if c.damp() {
                            self.event_str("command_damp_request", "");
                        }
                    }
                    Err(r) => self.event_str("command_rejected", r.as_str()),
                },
                Err(TransportError::InvalidCommand { error, .. }) => {
                    let r = CommandReject::Invalid(error);
                    self.commands.on_rejected(r);
                    self.event_str("command_rejected", r.as_str());
                }
                Err(_) => {
                    self.counters.command_errors += 1;
                    break;
                }
            }
        }
        self.command_rx = Some(rx);
    }

    /// Time since the last fresh packet, if any arrived.
    pub fn since_fresh(&self, now: Instant) -> Option<f64> {
        self.last_fresh.map(|t| now.saturating_duration_since(t).as_secs_f64())
    }

    /// First good packet: the estimator starts from the IMU orientation, the encoders, the pelvis
    /// above the lowest contact point (ground at z = 0), at rest.
    fn initialize(&mut self, jp: &[f64; 16], jv: &[f64; 16], quat: [f64; 4]) {
        let cassie = self.controller.cassie();
        let mut q = [0.0; 23];
        let n = quat.iter().map(|x| x * x).sum::<f64>().sqrt();
        for k in 0..4 {
            q[3 + k] = quat[k] / n;
        }
        q[7..].copy_from_slice(jp);
        let mut data = Data::new(&cassie.model);
        let mut z_min = 0.0f64;
        if forward_kinematics(&cassie.model, &mut data, &q).is_ok() {
            z_min = f64::INFINITY;
            for foot in &cassie.contacts {
                for c in foot {
                    z_min = z_min.min(point_position(&data, c.body, &c.point).z);
                }
            }
        }
        q[2] = if z_min.is_finite() { -z_min } else { 1.0 };
        let mut v = [0.0; 22];
        v[6..].copy_from_slice(jv);
        self.estimator.reset(&q, &v);
        self.initialized = true;
    }

    fn command_for(&mut self, out: &CassieOut, t_in: Instant) -> [f64; 3] {
        match self.cfg.command {
            CommandSource::Constant(c) => c,
            CommandSource::Service(_) => {
                let (v, change) = self.commands.velocity(t_in.saturating_duration_since(self.t0).as_secs_f64());
                match change {
                    TimeoutChange::TimedOut => self.event_str("command_timeout", ""),
                    TimeoutChange::Resumed => self.event_str("command_resumed", ""),
                    TimeoutChange::None => {}
                }
                v
            }
            CommandSource::Radio(max) => {
                let ch = &out.pelvis.radio.channel;
                let s = |x: f64, m: f64| if x.is_finite() { x.clamp(-1.0, 1.0) * m } else { 0.0 };
                [s(ch[0], max[0]), s(ch[1], max[1]), s(ch[3], max[2])]
            }
        }
    }

    /// Processes one packet; returns the command to publish.
    pub fn on_packet(&mut self, incoming: Incoming, t_in: Instant) -> CassieUserIn {
        self.counters.packets += 1;
        self.poll_commands(t_in);
        let gap_s = self.since_fresh(t_in).unwrap_or(0.0);
        self.last_fresh = Some(t_in);
        let (info, out) = match incoming {
            Incoming::Valid(r) => (r.info, Some(r.msg)),
            Incoming::Invalid(info, err) => {
                self.counters.invalid += 1;
                self.last_invalid = match err {
                    DecodeError::WrongLength { .. } => "length",
                    DecodeError::NonFinite { field, .. } | DecodeError::OutOfRange { field, .. } | DecodeError::BadFlag { field, .. } => {
                        field.name
                    }
                };
                self.bad_fields.add(self.last_invalid);
                (info, None)
            }
        };
        // Packet time from sequence numbers (robust to loss; bad sequence numbers do not advance it).
        let mut seq_lost = 0u8;
        match info.status {
            SeqStatus::First => {}
            SeqStatus::InOrder => self.t += PACKET_DT,
            SeqStatus::Gap { lost } => {
                seq_lost = lost;
                self.t += PACKET_DT * f64::from(lost + 1);
            }
            SeqStatus::Repeated | SeqStatus::Stale => self.counters.seq_bad += 1,
        }
        if !self.started && matches!(info.status, SeqStatus::First) {
            self.started = true;
        }
        let mut good = out.is_some() && !info.status.is_bad();
        let mut est_status = "none";
        let mut motors_enabled = false;
        let mut calibrated = true;
        let mut critical_code = false;
        let mut drive_fault = false;
        let mut max_rate = 0.0f64;
        if let (Some(o), true) = (out.as_ref(), good) {
            let radio = &o.pelvis.radio;
            motors_enabled = radio.channel[8] == 1.0 && radio.signals_good();
            calibrated = o.calibrated();
            critical_code = o.messages.iter().any(|&c| (600..700).contains(&c));
            drive_fault = o.motors().iter().any(|d| d.status_word & (1 << 3) != 0);
            let mut js = o.joint_state_with_offsets(&self.cfg.offsets);
            let heel = self.heel.solve(self.controller.cassie(), &js.position, &js.velocity);
            let hj = self.heel.joint_indices();
            for k in 0..2 {
                js.position[hj[k]] = heel.angle[k];
                js.velocity[hj[k]] = heel.rate[k];
            }
            for (i, &j) in MOTOR_JOINT.iter().enumerate() {
                self.motor_velocity[i] = js.velocity[j];
            }
            for j in 0..16 {
                if MEASURED[j] {
                    max_rate = max_rate.max(js.velocity[j].abs());
                }
            }
            let imu = o.imu();
            let check = validate_imu(o, &self.cfg.out_limits);
            for c in [check.gyro, check.accel, check.orientation, check.aux] {
                if let Err(DecodeError::NonFinite { field, .. } | DecodeError::OutOfRange { field, .. }) = c {
                    self.bad_fields.add(field.name);
                }
            }
            let imu_s = self.imu.apply(imu.gyro, imu.accel, &check);
            self.counters.imu_repaired += u64::from(imu_s.gyro_bad || imu_s.accel_bad);
            if !self.initialized && imu_s.orientation_ok && imu_s.usable {
                self.initialize(&js.position, &js.velocity, imu.orientation_wxyz);
            }
            good = heel.ok && imu_s.usable && self.initialized;
            if self.initialized {
                let sample = SensorSample {
                    t: self.t,
                    gyro: Vector3::from(imu_s.gyro),
                    accel: Vector3::from(imu_s.accel),
                    joint_position: js.position,
                    joint_velocity: js.velocity,
                };
                let e = self.estimator.step(&sample, None);
                est_status = e.status.as_str();
                let est_ok = e.status.is_ok() || matches!(e.status, EstimatorStatus::RejectedDt(estimator::DtFault::TooLarge));
                if !est_ok {
                    self.counters.estimator_bad += 1;
                }
                if e.status == EstimatorStatus::BridgedGap {
                    self.counters.estimator_bridged += 1;
                }
                good &= est_ok;
                self.est = Some(e);
            }
            self.command = self.command_for(o, t_in);
        }
        if !good {
            self.counters.bad += 1;
        }
        let facts = PacketFacts {
            motors_enabled: motors_enabled || !good,
            calibrated,
            critical_code,
            drive_fault,
            max_joint_rate: max_rate,
            good,
            gap_s,
            seq_lost,
        };
        // A bad packet says nothing about the radio: keep the last verdict by not tripping on it.
        let mode = self.supervisor.on_packet(&facts);
        if self.supervisor.rearm_refused() {
            self.event("command_rearm_refused", self.supervisor.damping());
        }
        // Controller at 1 kHz on good data (also while damping, so it stays warm).
        if good
            && self.t - self.t_ctrl >= CONTROL_DT - 1e-9
            && let Some(e) = self.est
        {
            {
                let cmd = fsm::Command { vx: self.command[0], vy: self.command[1], yaw_rate: self.command[2] };
                // The gait clock gets the touchdown detector's contacts (early), not the filter's.
                let (mut tau, info) = self.controller.step(self.t, &e.q, &e.v, cmd, Some(e.touchdown));
                self.note_command_rejection(info.command_rejection);
                self.counters.clamped += u64::from(clamp_torques(&mut tau));
                self.counters.controller_ticks += 1;
                if info.command != osc::Command::Qp {
                    self.counters.qp_fallback += 1;
                }
                if info.command == osc::Command::Damping {
                    self.supervisor.trip(DampReason::BadData);
                }
                self.ctrl_tau = tau;
                self.t_ctrl = self.t;
                if let Some(l) = &self.logs {
                    l.tick.log(self.log_ns(), self.controller.record());
                }
            }
        }
        let mode = if self.supervisor.damping().is_some() { Mode::Damping } else { mode };
        let tau = match mode {
            Mode::Running => {
                self.supervisor.set_last_good(&self.ctrl_tau);
                self.ctrl_tau
            }
            Mode::Fallback => self.supervisor.fallback_torques(),
            Mode::Damping => {
                self.counters.damping_packets += 1;
                damping_torques(&self.motor_velocity, self.cfg.safety.damping_gain, self.cfg.safety.damping_cap)
            }
        };
        self.note_transition(mode);
        let mut tau = tau;
        self.counters.clamped += u64::from(clamp_torques(&mut tau));
        self.last_record = RobotTick {
            t: self.t,
            latency_us: 0.0,
            mode: mode as u8,
            reason: self.supervisor.damping().map_or("", DampReason::as_str),
            seq: if out.is_none() { self.last_invalid } else { seq_name(info.status) },
            estimator: est_status,
            good,
            torque: tau,
            motor_velocity: self.motor_velocity,
            contacts: self.est.map_or([false; 2], |e| e.contacts),
            touchdown: self.est.map_or([false; 2], |e| e.touchdown),
            pelvis: self.est.map_or([0.0; 3], |e| [e.q[0], e.q[1], e.q[2]]),
            command: self.command,
        };
        self.update_status(mode, self.supervisor.damping(), good);
        CassieUserIn::from_motor_torques_clamped(&tau)
    }

    /// The controller refused this tick's velocity command (non-finite or outside its supported
    /// range; it goes on toward the last accepted one): counted, the status flag set while it
    /// lasts, an event when it starts (naming the axis) and when it ends.
    fn note_command_rejection(&mut self, r: Option<fsm::CommandRejection>) {
        let axis = r.map(|r| match r {
            fsm::CommandRejection::NonFinite { axis } | fsm::CommandRejection::OutOfRange { axis, .. } => axis,
        });
        self.counters.controller_command_rejections += u64::from(axis.is_some());
        match (self.controller_rejects, axis) {
            (false, Some(a)) => self.event_str("command_refused_by_controller", a),
            (true, None) => self.event_str("command_accepted_by_controller", ""),
            _ => {}
        }
        self.controller_rejects = axis.is_some();
    }

    fn note_transition(&mut self, mode: Mode) {
        let now = (mode, self.supervisor.damping());
        if now != self.last_event {
            let name = match mode {
                Mode::Running => "running",
                Mode::Fallback => "fallback",
                Mode::Damping => "damping",
            };
            self.event(name, now.1);
            self.last_event = now;
        }
    }

    /// After the packet's answer was sent: latency into the histogram and the log.
    pub fn after_send(&mut self, t_in: Instant, t_out: Instant) {
        let ns = t_out.saturating_duration_since(t_in).as_nanos() as u64;
        self.histogram.record(ns);
        self.last_record.latency_us = ns as f64 / 1000.0;
        if let Some(l) = &self.logs {
            l.robot.log(self.log_ns(), &self.last_record);
            if self.histogram.n.is_multiple_of(2000) {
                l.timing.log(self.log_ns(), &Timing::from_histogram(&self.histogram, false));
            }
        }
    }

    /// No fresh packet: the command to send (damping from the last q̇, zero once that is older
    /// than `stale_damping_s`), and whether the watchdog has expired.
    pub fn on_silence(&mut self, now: Instant, reason: DampReason) -> CassieUserIn {
        let age = self.since_fresh(now).unwrap_or(f64::INFINITY);
        let s = self.cfg.safety;
        let tau =
            if age <= s.stale_damping_s { damping_torques(&self.motor_velocity, s.damping_gain, s.damping_cap) } else { [0.0; NUM_MOTORS] };
        self.counters.damping_packets += 1;
        let rec = RobotTick {
            t: self.t,
            mode: Mode::Damping as u8,
            reason: reason.as_str(),
            seq: "silence",
            torque: tau,
            motor_velocity: self.motor_velocity,
            ..RobotTick::EMPTY
        };
        self.last_record = rec;
        if let Some(l) = &self.logs {
            l.robot.log(self.log_ns(), &rec);
        }
        let now_ev = (Mode::Damping, Some(reason));
        if now_ev != self.last_event {
            self.event(if reason == DampReason::Watchdog { "watchdog" } else { "damping" }, Some(reason));
            self.last_event = now_ev;
        }
        self.update_status(Mode::Damping, Some(reason), false);
        CassieUserIn::from_motor_torques_clamped(&tau)
    }

    /// Damping for the current state (shutdown), from the last q̇.
    pub fn damping_command(&self) -> CassieUserIn {
        let s = self.cfg.safety;
        CassieUserIn::from_motor_torques_clamped(&damping_torques(&self.motor_velocity, s.damping_gain, s.damping_cap))
    }

    /// Logs the final histogram and finishes the log; returns records dropped (if logging).
    pub fn finish_log(&mut self) -> Option<Result<u64, String>> {
        let logs = self.logs.take()?;
        logs.timing.log(self.t0.elapsed().as_nanos() as u64, &Timing::from_histogram(&self.histogram, true));
        let dropped = logs.tick.dropped() + logs.robot.dropped() + logs.safety.dropped() + logs.timing.dropped();
        drop((logs.tick, logs.robot, logs.safety, logs.timing));
        Some(logs.logger.finish().map(|_| dropped).map_err(|e| e.to_string()))
    }

    /// Packet time (s).
    pub fn time(&self) -> f64 {
        self.t
    }

    /// The estimator's latest output (None before the first good packet).
    pub fn estimate(&self) -> Option<EstimatorOutput> {
        self.est
    }

    /// The record of the last packet (mode, reason, torques sent, …), as logged on `/robot/tick`.
    pub fn last_tick(&self) -> RobotTick {
        self.last_record
    }

    /// The motor velocities of the last good packet (rad/s, joint side, motor order).
    pub fn motor_velocity(&self) -> [f64; NUM_MOTORS] {
        self.motor_velocity
    }

    /// The velocity command of the last good packet (vx, vy m/s, yaw rate rad/s).
    pub fn command(&self) -> [f64; 3] {
        self.command
    }
}

impl Robot {
    /// The controller (its last tick's record says how the QP was solved).
    pub fn controller(&self) -> &Controller {
        &self.controller
    }
}
