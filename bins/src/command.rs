//! Velocity commands from the operator's command service (`--command-source service`).
//!
//! Rules ([`CommandLatch`]):
//! * a command is **accepted** if it passes [`cassie_io::validate_command`] against the
//!   configured [`CommandLimits`] and its sequence number is greater than the last accepted one;
//!   its velocities are latched and used until the next accepted command;
//! * anything else is **rejected** (counted, logged as a `/robot/safety` `command_rejected`
//!   event naming the field or `stale_seq`) and never applied: the latched command stays;
//! * **timeout**: when no command has been accepted for `timeout_s` (default 0.5 s, and before
//!   the first one), the velocity command is (0, 0, 0): the controller keeps running in place, its
//!   command filter ramping the speed down; it is not a damping trip (stopping a running robot's
//!   torques would drop it). Leaving and entering the timeout are logged (`command_timeout`,
//!   `command_resumed`);
//! * requests (re-arm, damp) of accepted commands go to the supervisor
//!   ([`crate::safety::Supervisor::on_command`]), which owns the re-arm rules.
//!
//! Times are seconds on the binary's monotonic clock (wall time since start, not packet time:
//! the timeout is about the operator's link).

use cassie_io::{CommandError, CommandLimits, CommandMsg, validate_command};

/// Settings of the command service input. Plain data.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommandSettings {
    /// Bounds a command must be within. Default [`CommandLimits::default`].
    pub limits: CommandLimits,
    /// No accepted command for this long (s) → velocity command zero. Default 0.5.
    pub timeout_s: f64,
}

impl Default for CommandSettings {
    fn default() -> Self {
        Self { limits: CommandLimits::default(), timeout_s: 0.5 }
    }
}

/// Why a received command was not applied.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum CommandReject {
    /// It failed validation.
    #[error("{0}")]
    Invalid(CommandError),
    /// Its sequence number is not newer than the last accepted one (repeated or older).
    #[error("command seq {seq} is not newer than the last accepted {last}")]
    StaleSeq {
        /// Its sequence number.
        seq: u64,
        /// The last accepted one.
        last: u64,
    },
}

impl CommandReject {
    /// Log name: the field (`vx`, `vy`, `yaw_rate`, `requests`) or `stale_seq` (no allocation).
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::Invalid(e) => e.field_name(),
            Self::StaleSeq { .. } => "stale_seq",
        }
    }
}

/// Counters of the command input, reported at exit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CommandCounters {
    /// Commands accepted.
    pub accepted: u64,
    /// Commands rejected (invalid or stale).
    pub rejected: u64,
    /// Of the rejected, those with a stale sequence number.
    pub stale: u64,
    /// Times the command timed out after having been valid.
    pub timeouts: u64,
    /// Accepted commands carrying the re-arm request.
    pub rearm_requests: u64,
    /// Accepted commands carrying the damp request.
    pub damp_requests: u64,
}

/// The latched velocity command and the rules above. No heap.
#[derive(Clone, Copy, Debug)]
pub struct CommandLatch {
    settings: CommandSettings,
    last_seq: Option<u64>,
    latched: [f64; 3],
    last_accept_s: Option<f64>,
    timed_out: bool,
    /// Counters.
    pub counters: CommandCounters,
    /// Log name of the last rejection ("" if none).
    pub last_rejected: &'static str,
    rejected_last: bool,
}

/// Whether [`CommandLatch::velocity`] crossed the timeout on this call.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimeoutChange {
    /// No change.
    None,
    /// The command just timed out (velocity now zero).
    TimedOut,
    /// A command arrived after a timeout.
    Resumed,
}

impl CommandLatch {
    /// Nothing latched yet (velocity zero).
    pub fn new(settings: CommandSettings) -> Self {
        Self {
            settings,
            last_seq: None,
            latched: [0.0; 3],
            last_accept_s: None,
            timed_out: true,
            counters: CommandCounters::default(),
            last_rejected: "",
            rejected_last: false,
        }
    }

    /// The settings.
    pub fn settings(&self) -> &CommandSettings {
        &self.settings
    }

    /// A command received at `now_s` (s): validates it (again: cheap, and the receiver's limits
    /// might differ), checks its sequence number, latches it. Returns it if accepted.
    pub fn on_command(&mut self, c: &CommandMsg, now_s: f64) -> Result<CommandMsg, CommandReject> {
        let verdict = match (validate_command(c, &self.settings.limits), self.last_seq) {
            (Err(e), _) => Err(CommandReject::Invalid(e)),
            (Ok(()), Some(last)) if c.seq <= last => Err(CommandReject::StaleSeq { seq: c.seq, last }),
            (Ok(()), _) => Ok(*c),
        };
        match verdict {
            Ok(c) => {
                self.last_seq = Some(c.seq);
                self.rejected_last = false;
                self.latched = c.velocities();
                self.last_accept_s = Some(now_s);
                self.counters.accepted += 1;
                self.counters.rearm_requests += u64::from(c.rearm());
                self.counters.damp_requests += u64::from(c.damp());
            }
            Err(r) => self.on_rejected(r),
        }
        verdict
    }

    /// A command the receiver already rejected (it failed validation there): counted.
    pub fn on_rejected(&mut self, r: CommandReject) {
        self.counters.rejected += 1;
        self.counters.stale += u64::from(matches!(r, CommandReject::StaleSeq { .. }));
        self.last_rejected = r.as_str();
        self.rejected_last = true;
    }

    /// The last command received was rejected (no command accepted since): the latched one,
    /// the last valid command, is in use. Reported in the status ([`cassie_io::status::FLAG_COMMAND_REJECTED`]).
    pub fn last_was_rejected(&self) -> bool {
        self.rejected_last
    }

    /// The velocity command at `now_s` (m/s, m/s, rad/s): the latched one, or zero once no
    /// command has been accepted for `timeout_s` (and before the first).
    pub fn velocity(&mut self, now_s: f64) -> ([f64; 3], TimeoutChange) {
        let fresh = self.last_accept_s.is_some_and(|t| now_s - t <= self.settings.timeout_s);
        let change = match (self.timed_out, fresh) {
            (true, true) => TimeoutChange::Resumed,
            (false, false) => {
                self.counters.timeouts += 1;
                TimeoutChange::TimedOut
            }
            _ => TimeoutChange::None,
        };
        self.timed_out = !fresh;
        (if fresh { self.latched } else { [0.0; 3] }, change)
    }
}
