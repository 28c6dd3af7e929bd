//! The safety supervisor: what may reach the motors, whatever the controller says.
//!
//! States: **Running** (controller torques, clamped) or **Damping** with a reason (torques
//! −K_d·q̇, clamped; after `stale_damping_s` without fresh data, zero). Damping is latched: only
//! an explicit re-arm leaves it, never time. What counts as a re-arm depends on
//! [`RearmSource`]: with the radio, the SA channel going to exactly 1 after having been anything
//! else; with the command service, a command carrying the re-arm request that follows a command
//! without it, both received after the latch (the same edge, so a request held set in every
//! message never re-arms on its own after a later fault). Either way, also the first connection
//! with `arm_on_connect`. Short bad-data spells go through the OSC issue's fallback first (the
//! last good torque decaying with `decay_tau_s`), then damping if they last `bad_data_limit`
//! packets.

use cassie_io::model::{NUM_MOTORS, torque_limit};

/// Why the supervisor is damping (also the `reason` code in the log).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum DampReason {
    /// Not armed yet (waiting for the radio's SA switch or the first connection).
    NotArmed = 1,
    /// Radio kill switch (channel 8 ≠ 1) or a radio signal flag false.
    KillSwitch = 2,
    /// No fresh robot-out within the watchdog time.
    Watchdog = 3,
    /// The peer restarted (a long silence or a sequence jump).
    PeerRestart = 4,
    /// A joint rate above the trip level.
    VelocityTrip = 5,
    /// Bad data (invalid packet, repeated/stale sequence, estimator not healthy, QP failure)
    /// persisted beyond the fallback.
    BadData = 6,
    /// Shutdown requested (SIGINT/SIGTERM).
    Shutdown = 7,
    /// The robot reports it is not calibrated.
    NotCalibrated = 8,
    /// A drive reports a fault (CiA-402 status word bit 3).
    DriveFault = 9,
    /// The operator's command asked for damping (command service, damp request).
    OperatorDamp = 10,
}

impl DampReason {
    /// Snake-case name (no allocation): `cassie_io::status::REASON_NAMES` by code, the names of
    /// the log and of the status service.
    pub fn as_str(self) -> &'static str {
        cassie_io::status::REASON_NAMES[self as usize]
    }
}

/// What the supervisor lets through on this packet.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Mode {
    /// Controller torques (clamped).
    Running = 0,
    /// The last good torque, decaying (bad data, within the fallback window).
    Fallback = 1,
    /// Damping (latched until re-armed).
    Damping = 2,
}

/// What re-arms a latched damping (besides `arm_on_connect`'s first connection).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum RearmSource {
    /// The radio's SA channel: a rising edge to exactly 1 after the latch. Default.
    #[default]
    Radio,
    /// The command service: a re-arm request following a command without it, both after the
    /// latch ([`Supervisor::on_command`]). The radio's SA still kills (STO) but does not re-arm.
    Command,
}

/// Settings of the supervisor. Plain data; every field has a default.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SafetySettings {
    /// Joint-rate trip level (rad/s), any measured joint. Default 20 (the authors').
    pub velocity_trip: f64,
    /// Damping gain K_d (N·m·s/rad, joint side). Default 5 (the OSC's damping fallback).
    pub damping_gain: f64,
    /// Damping torque cap (N·m), below the joint-side limits. Default 100.
    pub damping_cap: f64,
    /// Watchdog: no fresh robot-out for this long (s) → damping. Default 0.005.
    pub watchdog_s: f64,
    /// A silence this long (s), or a sequence jump over `restart_seq_jump`, is a peer restart.
    /// Default 0.05.
    pub restart_gap_s: f64,
    /// Sequence gap (packets lost) counted as a restart. Default 40.
    pub restart_seq_jump: u8,
    /// Damping without fresh data uses the last q̇ for this long (s), then sends zero. Default 0.05.
    pub stale_damping_s: f64,
    /// Consecutive bad packets handled by the decaying fallback before damping. Default 20 (10 ms).
    pub bad_data_limit: u32,
    /// Time constant of the decaying fallback (s). Default 0.02 (the OSC's).
    pub decay_tau_s: f64,
    /// Arm on the first connection without a radio edge. Default false.
    pub arm_on_connect: bool,
    /// What re-arms. Default [`RearmSource::Radio`].
    pub rearm_source: RearmSource,
}

impl Default for SafetySettings {
    fn default() -> Self {
        Self {
            velocity_trip: 20.0,
            damping_gain: 5.0,
            damping_cap: 100.0,
            watchdog_s: 0.005,
            restart_gap_s: 0.05,
            restart_seq_jump: 40,
            stale_damping_s: 0.05,
            bad_data_limit: 20,
            decay_tau_s: 0.02,
            arm_on_connect: false,
            rearm_source: RearmSource::Radio,
        }
    }
}

/// Clamps each torque to its joint-side limit; NaN/inf become 0. Returns how many were changed.
pub fn clamp_torques(tau: &mut [f64; NUM_MOTORS]) -> u32 {
    let mut n = 0;
    for (i, t) in tau.iter_mut().enumerate() {
        let l = torque_limit(i);
        let c = if t.is_finite() { t.clamp(-l, l) } else { 0.0 };
        if c != *t {
            n += 1;
        }
        *t = c;
    }
    n
}

/// Damping torques −K_d·q̇ (motor order, joint side), capped and clamped.
pub fn damping_torques(motor_velocity: &[f64; NUM_MOTORS], gain: f64, cap: f64) -> [f64; NUM_MOTORS] {
    let mut tau = [0.0; NUM_MOTORS];
    for i in 0..NUM_MOTORS {
        let v = motor_velocity[i];
        tau[i] = if v.is_finite() { (-gain * v).clamp(-cap, cap) } else { 0.0 };
    }
    clamp_torques(&mut tau);
    tau
}

/// The supervisor's state.
#[derive(Clone, Copy, Debug)]
pub struct Supervisor {
    /// Settings.
    pub settings: SafetySettings,
    damping: Option<DampReason>,
    /// SA was seen ≠ 1 since the last latch (a rising edge re-arms).
    sa_was_off: bool,
    /// A command without the re-arm request was accepted since the last latch.
    cmd_released: bool,
    /// A re-arm request (after a release) waits for the next packet.
    cmd_rearm: bool,
    /// The last packet consumed a command re-arm request it could not honour.
    rearm_refused: bool,
    /// A shutdown was requested: nothing re-arms any more.
    shutting_down: bool,
    connected_once: bool,
    bad_run: u32,
    last_good: [f64; NUM_MOTORS],
}

/// Inputs of one fresh packet, as the supervisor sees them.
#[derive(Clone, Copy, Debug)]
pub struct PacketFacts {
    /// Radio channel 8 (SA) is exactly 1 and both radio signal flags are good.
    pub motors_enabled: bool,
    /// `isCalibrated`.
    pub calibrated: bool,
    /// A 600-series (critical) diagnostic code is active: arming is refused (not a trip: 630/635
    /// are raised by Agility's own limiter while running).
    pub critical_code: bool,
    /// A drive's status word has the fault bit (3) set.
    pub drive_fault: bool,
    /// The largest |q̇| over the measured joints (rad/s).
    pub max_joint_rate: f64,
    /// The packet (and everything derived from it) is good.
    pub good: bool,
    /// Silence before this packet (s).
    pub gap_s: f64,
    /// Sequence numbers skipped before this packet.
    pub seq_lost: u8,
}

impl Supervisor {
    /// Starts disarmed.
    pub fn new(settings: SafetySettings) -> Self {
        Self {
            settings,
            damping: Some(DampReason::NotArmed),
            sa_was_off: false,
            cmd_released: false,
            cmd_rearm: false,
            rearm_refused: false,
            shutting_down: false,
            connected_once: false,
            bad_run: 0,
            last_good: [0.0; NUM_MOTORS],
        }
    }

    /// The current damping reason, if damping.
    pub fn damping(&self) -> Option<DampReason> {
        self.damping
    }

    /// Latches damping with `reason` (keeps the first reason until re-armed).
    /// [`DampReason::Shutdown`] is final: no re-arm of either kind leaves it.
    pub fn trip(&mut self, reason: DampReason) {
        self.shutting_down |= reason == DampReason::Shutdown;
        if self.damping.is_none() || self.damping == Some(DampReason::NotArmed) {
            self.damping = Some(reason);
        }
        self.sa_was_off = false;
        self.cmd_released = false;
        self.cmd_rearm = false;
    }

    /// An accepted operator command (validated, new sequence number), between packets: a damp
    /// request latches [`DampReason::OperatorDamp`]; a re-arm request is noted for the next
    /// packet only if a command without it came first since the latch (the edge), and is
    /// consumed by that packet whether or not it can arm. Ignored unless
    /// `rearm_source == Command`, except the damp request, which always damps.
    pub fn on_command(&mut self, rearm: bool, damp: bool) {
        if damp {
            self.trip(DampReason::OperatorDamp);
            return;
        }
        if self.settings.rearm_source != RearmSource::Command {
            return;
        }
        if rearm {
            self.cmd_rearm = self.cmd_released;
            self.cmd_released = false;
        } else {
            self.cmd_released = true;
        }
    }

    /// The last packet consumed a command re-arm request but could not arm (radio off,
    /// uncalibrated, a critical code, a drive fault or bad data).
    pub fn rearm_refused(&self) -> bool {
        self.rearm_refused
    }

    /// Updates the state with a fresh packet; returns the mode for it.
    pub fn on_packet(&mut self, f: &PacketFacts) -> Mode {
        let s = self.settings;
        // Peer restart: long silence or sequence jump after a first connection.
        if self.connected_once && (f.gap_s >= s.restart_gap_s || f.seq_lost >= s.restart_seq_jump) {
            self.trip(DampReason::PeerRestart);
        }
        // Re-arm: only on SA's rising edge (or the very first connection with arm_on_connect).
        if !f.motors_enabled {
            self.sa_was_off = true;
        }
        let first = !self.connected_once;
        self.connected_once = true;
        let edge = match s.rearm_source {
            RearmSource::Radio => self.sa_was_off,
            RearmSource::Command => self.cmd_rearm,
        };
        let can_arm = f.motors_enabled && f.calibrated && !f.critical_code && !f.drive_fault && f.good && !self.shutting_down;
        self.rearm_refused = self.cmd_rearm && self.damping.is_some() && !can_arm;
        if self.damping.is_some() && can_arm && (edge || (first && s.arm_on_connect)) {
            self.damping = None;
            self.bad_run = 0;
            self.sa_was_off = false;
        }
        self.cmd_rearm = false; // one packet's chance, never held
        if !f.motors_enabled {
            self.trip(DampReason::KillSwitch);
            self.sa_was_off = true;
        }
        if !f.calibrated {
            self.trip(DampReason::NotCalibrated);
        }
        if f.drive_fault {
            self.trip(DampReason::DriveFault);
        }
        if f.max_joint_rate.is_finite() && f.max_joint_rate > s.velocity_trip {
            self.trip(DampReason::VelocityTrip);
        }
        if f.good {
            self.bad_run = 0;
        } else {
            self.bad_run = self.bad_run.saturating_add(1);
            if self.bad_run > s.bad_data_limit {
                self.trip(DampReason::BadData);
            }
        }
        match (self.damping, f.good) {
            (Some(_), _) => Mode::Damping,
            (None, true) => Mode::Running,
            (None, false) => Mode::Fallback,
        }
    }

    /// Torque of the decaying fallback for the current bad run (packets of 0.5 ms).
    pub fn fallback_torques(&self) -> [f64; NUM_MOTORS] {
        let k = (-(self.bad_run as f64) * 0.0005 / self.settings.decay_tau_s).exp();
        let mut tau = self.last_good.map(|t| t * k);
        clamp_torques(&mut tau);
        tau
    }

    /// Remembers the torque last sent while running (for the fallback).
    pub fn set_last_good(&mut self, tau: &[f64; NUM_MOTORS]) {
        self.last_good = *tau;
    }

    /// Consecutive bad packets.
    pub fn bad_run(&self) -> u32 {
        self.bad_run
    }
}
