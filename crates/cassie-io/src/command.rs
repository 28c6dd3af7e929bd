//! The operator's command message: a velocity command for the running controller plus one-shot
//! re-arm and damp requests, sent to the robot binary over the `{prefix}/command` iceoryx2
//! service ([`crate::transport::command`]) instead of the radio sticks.
//!
//! The message is plain data ([`CommandMsg`], `#[repr(C)]`, `Copy`, `ZeroCopySend`, 40 bytes, no
//! padding) with a typed check ([`validate_command`]): every velocity finite and within
//! [`CommandLimits`], no unknown request bit, not both requests at once. Sequence numbers are the
//! receiver's business (the robot binary accepts only increasing ones).

use core::fmt;
use iceoryx2::prelude::ZeroCopySend;

/// Request bit: re-arm (leave a latched damping). One-shot: see the robot binary's rules.
pub const REQUEST_REARM: u64 = 1 << 0;
/// Request bit: damp now (latched until re-armed), whatever the controller does.
pub const REQUEST_DAMP: u64 = 1 << 1;
/// Every request bit this version knows; any other bit makes a message invalid.
pub const KNOWN_REQUESTS: u64 = REQUEST_REARM | REQUEST_DAMP;

/// One operator command (service `{prefix}/command`).
///
/// Velocities are the running controller's command: expressed in the pelvis heading (yaw)
/// frame, x forward, y to the left, yaw rate about world z (counter-clockwise positive).
#[repr(C)]
// The ZeroCopySend derive is an `unsafe impl` of a marker trait: sound for this `#[repr(C)]`
// type of integers and floats only (no bool, no enum, no pointers, no heap).
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("cassie_io::CommandMsg/1")]
pub struct CommandMsg {
    /// Sequence number: strictly increasing per sender. The shipped senders
    /// ([`crate::CommandPublisher::next_seq`]) use nanoseconds since the UNIX epoch, bumped by one
    /// when the clock has not advanced, so successive senders on one machine keep the order.
    pub seq: u64,
    /// Desired forward (sagittal) speed (m/s).
    pub vx: f64,
    /// Desired lateral speed (m/s, + to the left).
    pub vy: f64,
    /// Desired yaw rate (rad/s, + counter-clockwise seen from above).
    pub yaw_rate: f64,
    /// Request bits: [`REQUEST_REARM`], [`REQUEST_DAMP`]; 0 for a plain velocity command.
    pub requests: u64,
}

impl CommandMsg {
    /// A plain velocity command (m/s, m/s, rad/s) with no request.
    pub fn velocity(seq: u64, vx: f64, vy: f64, yaw_rate: f64) -> Self {
        Self { seq, vx, vy, yaw_rate, requests: 0 }
    }
    /// The same command carrying the re-arm request.
    #[must_use]
    pub fn with_rearm(mut self) -> Self {
        self.requests |= REQUEST_REARM;
        self
    }
    /// The same command carrying the damp request.
    #[must_use]
    pub fn with_damp(mut self) -> Self {
        self.requests |= REQUEST_DAMP;
        self
    }
    /// Whether the re-arm bit is set.
    pub fn rearm(&self) -> bool {
        self.requests & REQUEST_REARM != 0
    }
    /// Whether the damp bit is set.
    pub fn damp(&self) -> bool {
        self.requests & REQUEST_DAMP != 0
    }
    /// (vx, vy, yaw rate) as an array (m/s, m/s, rad/s).
    pub fn velocities(&self) -> [f64; 3] {
        [self.vx, self.vy, self.yaw_rate]
    }
}

/// A field of [`CommandMsg`], for errors.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CommandField {
    /// [`CommandMsg::vx`].
    Vx,
    /// [`CommandMsg::vy`].
    Vy,
    /// [`CommandMsg::yaw_rate`].
    YawRate,
}

impl CommandField {
    /// The field's name as in [`CommandMsg`] (no allocation).
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Vx => "vx",
            Self::Vy => "vy",
            Self::YawRate => "yaw_rate",
        }
    }
}

impl fmt::Display for CommandField {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Why a command was rejected by [`validate_command`]. `Copy`, no heap.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum CommandError {
    /// A velocity is NaN or ±inf.
    #[error("command {field} is not finite ({value})")]
    NonFinite {
        /// The field.
        field: CommandField,
        /// Its value.
        value: f64,
    },
    /// A velocity is outside the configured bounds.
    #[error("command {field} = {value} is outside [{min}, {max}]")]
    OutOfRange {
        /// The field.
        field: CommandField,
        /// Its value (m/s or rad/s).
        value: f64,
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
    },
    /// A request bit this version does not know is set.
    #[error("command requests has unknown bits {bits:#x}")]
    UnknownRequest {
        /// The unknown bits.
        bits: u64,
    },
    /// Re-arm and damp requested in one message.
    #[error("command requests both re-arm and damp")]
    ConflictingRequests,
}

impl CommandError {
    /// A short name for logs: the field (`vx`, `vy`, `yaw_rate`) or `requests` (no allocation).
    pub fn field_name(&self) -> &'static str {
        match self {
            Self::NonFinite { field, .. } | Self::OutOfRange { field, .. } => field.as_str(),
            Self::UnknownRequest { .. } | Self::ConflictingRequests => "requests",
        }
    }
}

/// Bounds applied by [`validate_command`]. Plain data; the defaults are this crate's choice,
/// above the robot binary's default radio full-stick values (1.5 m/s, 0.3 m/s, 0.5 rad/s) so that
/// whatever the radio could command passes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommandLimits {
    /// Allowed forward speed [min, max] (m/s). Default [−1.0, 2.0].
    pub vx: [f64; 2],
    /// Largest |lateral speed| (m/s). Default 0.5.
    pub vy_max: f64,
    /// Largest |yaw rate| (rad/s). Default 1.0.
    pub yaw_rate_max: f64,
}

impl Default for CommandLimits {
    fn default() -> Self {
        Self { vx: [-1.0, 2.0], vy_max: 0.5, yaw_rate_max: 1.0 }
    }
}

/// Why a [`CommandLimits`] is unusable.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum CommandLimitsError {
    /// A bound is NaN/inf, a min exceeds its max, or a magnitude bound is negative.
    #[error("command limit {field} is not a valid bound: {min} … {max}")]
    Invalid {
        /// The field the bound applies to.
        field: CommandField,
        /// Lower bound as given.
        min: f64,
        /// Upper bound as given.
        max: f64,
    },
}

impl CommandLimits {
    /// Checks the limits themselves: finite, ordered (and containing 0, so that "stop" is always
    /// a valid command).
    pub fn validate(&self) -> Result<(), CommandLimitsError> {
        let ranges = [
            (CommandField::Vx, self.vx[0], self.vx[1]),
            (CommandField::Vy, -self.vy_max, self.vy_max),
            (CommandField::YawRate, -self.yaw_rate_max, self.yaw_rate_max),
        ];
        for (field, min, max) in ranges {
            if !(min.is_finite() && max.is_finite() && min <= 0.0 && 0.0 <= max) {
                return Err(CommandLimitsError::Invalid { field, min, max });
            }
        }
        Ok(())
    }

    fn range(&self, field: CommandField) -> (f64, f64) {
        match field {
            CommandField::Vx => (self.vx[0], self.vx[1]),
            CommandField::Vy => (-self.vy_max, self.vy_max),
            CommandField::YawRate => (-self.yaw_rate_max, self.yaw_rate_max),
        }
    }
}

/// Checks a command: every velocity finite and within `lim`, no unknown request bit, not re-arm
/// and damp together. Returns the first failure. Allocation-free.
///
/// ```
/// # use cassie_io::command::*;
/// let lim = CommandLimits::default();
/// assert!(validate_command(&CommandMsg::velocity(1, 1.0, 0.0, 0.0).with_rearm(), &lim).is_ok());
/// let e = validate_command(&CommandMsg::velocity(2, 1.0, f64::NAN, 0.0), &lim).unwrap_err();
/// assert_eq!(e.field_name(), "vy");
/// ```
pub fn validate_command(c: &CommandMsg, lim: &CommandLimits) -> Result<(), CommandError> {
    for (field, value) in [(CommandField::Vx, c.vx), (CommandField::Vy, c.vy), (CommandField::YawRate, c.yaw_rate)] {
        if !value.is_finite() {
            return Err(CommandError::NonFinite { field, value });
        }
        let (min, max) = lim.range(field);
        if !(min..=max).contains(&value) {
            return Err(CommandError::OutOfRange { field, value, min, max });
        }
    }
    let unknown = c.requests & !KNOWN_REQUESTS;
    if unknown != 0 {
        return Err(CommandError::UnknownRequest { bits: unknown });
    }
    if c.rearm() && c.damp() {
        return Err(CommandError::ConflictingRequests);
    }
    Ok(())
}

/// Compile-time checks: `Copy` and the 40-byte, padding-free layout other processes rely on.
const _: () = {
    const fn ensure_copy<T: Copy>() {}
    ensure_copy::<CommandMsg>();
    assert!(core::mem::size_of::<CommandMsg>() == 40);
    assert!(core::mem::align_of::<CommandMsg>() == 8);
};
