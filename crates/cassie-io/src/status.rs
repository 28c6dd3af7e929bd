//! The robot binary's status message: what an operator needs to see while Cassie runs (the
//! supervisor's mode and damping reason, the command in use, packet and fault counters, tick
//! latency), published over the `{prefix}/status` iceoryx2 service
//! ([`crate::transport::status`]) a few times per second.
//!
//! Plain data ([`StatusMsg`], `#[repr(C)]`, `Copy`, `ZeroCopySend`, 136 bytes, no padding). Codes
//! are small integers with names in [`MODE_NAMES`] and [`REASON_NAMES`], the names the robot
//! binary writes in its MCAP log.

use iceoryx2::prelude::ZeroCopySend;

/// Names of [`StatusMsg::mode`]: 0 running (controller torques), 1 fallback (the last good torque
/// decaying), 2 damping.
pub const MODE_NAMES: [&str; 3] = ["running", "fallback", "damping"];

/// Names of [`StatusMsg::reason`], the supervisor's damping reasons by code ("" for 0: not
/// damping).
pub const REASON_NAMES: [&str; 11] = [
    "",
    "not_armed",
    "kill_switch",
    "watchdog",
    "peer_restart",
    "velocity_trip",
    "bad_data",
    "shutdown",
    "not_calibrated",
    "drive_fault",
    "operator_damp",
];

/// Flag: the last status of this binary (it is shutting down or has shut down).
pub const FLAG_FINAL: u64 = 1 << 0;
/// Flag: the command comes from the operator's command service (else radio or constant).
pub const FLAG_COMMAND_SERVICE: u64 = 1 << 1;
/// Flag: the estimator reports the left foot in contact.
pub const FLAG_CONTACT_LEFT: u64 = 1 << 2;
/// Flag: the estimator reports the right foot in contact.
pub const FLAG_CONTACT_RIGHT: u64 = 1 << 3;
/// Flag: the last packet was good (valid, in sequence, estimator healthy).
pub const FLAG_GOOD: u64 = 1 << 4;
/// Flag: the last operator command received was rejected (invalid or stale), or the controller
/// rejected the velocity command; the command in use ([`StatusMsg::command`]) is the last valid
/// one.
pub const FLAG_COMMAND_REJECTED: u64 = 1 << 5;

/// One status sample of the robot binary (service `{prefix}/status`). The default is the state
/// before the first packet: damping, not armed, every counter 0.
#[repr(C)]
// The ZeroCopySend derive is an `unsafe impl` of a marker trait: sound for this `#[repr(C)]`
// type of integers and floats only (no bool, no enum, no pointers, no heap).
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend)]
#[type_name("cassie_io::StatusMsg/1")]
pub struct StatusMsg {
    /// Publication counter of this binary (1, 2, …).
    pub seq: u64,
    /// The binary's packet clock (s since the first robot-out packet, 0.5 ms per packet).
    pub t: f64,
    /// Mode code ([`MODE_NAMES`]).
    pub mode: u32,
    /// Damping reason code ([`REASON_NAMES`]); 0 unless damping.
    pub reason: u32,
    /// Velocity command in use: forward, lateral (m/s), yaw rate (rad/s).
    pub command: [f64; 3],
    /// Robot-out packets processed.
    pub packets: u64,
    /// Packets judged bad.
    pub bad: u64,
    /// Watchdog expiries (keepalives sent without fresh robot-out).
    pub watchdog: u64,
    /// Controller ticks.
    pub controller_ticks: u64,
    /// Controller ticks whose command was not the QP's.
    pub qp_fallback: u64,
    /// Operator commands accepted and rejected.
    pub commands_accepted: u64,
    /// Operator commands rejected.
    pub commands_rejected: u64,
    /// Tick latency (packet in → torque out): median and 99.9th percentile so far (µs).
    pub latency_median_us: f64,
    /// See `latency_median_us`.
    pub latency_p999_us: f64,
    /// Ticks over the deadline so far.
    pub deadline_misses: u64,
    /// Flags: [`FLAG_FINAL`], [`FLAG_COMMAND_SERVICE`], [`FLAG_CONTACT_LEFT`],
    /// [`FLAG_CONTACT_RIGHT`], [`FLAG_GOOD`].
    pub flags: u64,
}

/// Mode code of damping (see [`MODE_NAMES`]).
pub const MODE_DAMPING: u32 = 2;
/// Reason code of "not armed" (see [`REASON_NAMES`]).
pub const REASON_NOT_ARMED: u32 = 1;

impl Default for StatusMsg {
    fn default() -> Self {
        Self {
            seq: 0,
            t: 0.0,
            mode: MODE_DAMPING,
            reason: REASON_NOT_ARMED,
            command: [0.0; 3],
            packets: 0,
            bad: 0,
            watchdog: 0,
            controller_ticks: 0,
            qp_fallback: 0,
            commands_accepted: 0,
            commands_rejected: 0,
            latency_median_us: 0.0,
            latency_p999_us: 0.0,
            deadline_misses: 0,
            flags: 0,
        }
    }
}

impl StatusMsg {
    /// The mode's name ("?" for an unknown code).
    pub fn mode_name(&self) -> &'static str {
        MODE_NAMES.get(self.mode as usize).copied().unwrap_or("?")
    }
    /// The damping reason's name ("" when not damping, "?" for an unknown code).
    pub fn reason_name(&self) -> &'static str {
        REASON_NAMES.get(self.reason as usize).copied().unwrap_or("?")
    }
    /// Whether all of `flag`'s bits are set.
    pub fn has(&self, flag: u64) -> bool {
        self.flags & flag == flag
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_has_no_padding() {
        let fields = 8 + 8 + 4 + 4 + 3 * 8 + 7 * 8 + 2 * 8 + 8 + 8;
        assert_eq!(core::mem::size_of::<StatusMsg>(), fields);
        assert_eq!(core::mem::size_of::<StatusMsg>(), 136);
        assert_eq!(core::mem::align_of::<StatusMsg>(), 8);
    }

    #[test]
    fn the_default_is_damping_not_armed() {
        let s = StatusMsg::default();
        assert_eq!((s.mode_name(), s.reason_name(), s.packets), ("damping", "not_armed", 0));
    }

    #[test]
    fn names_by_code() {
        let s = StatusMsg { mode: 2, reason: 3, ..StatusMsg::default() };
        assert_eq!((s.mode_name(), s.reason_name()), ("damping", "watchdog"));
        let s = StatusMsg { mode: 7, reason: 99, ..StatusMsg::default() };
        assert_eq!((s.mode_name(), s.reason_name()), ("?", "?"));
    }
}
