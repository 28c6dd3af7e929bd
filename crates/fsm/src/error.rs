//! Typed errors of the gait clock and the reference generators.
//!
//! All variants are `Copy` and carry only `&'static str` and numbers, so returning one on the
//! 2 kHz path never allocates.

/// Error of a settings check, a clock update or a reference construction.
///
/// On every `Err` the object that returned it is left unchanged, so the caller can hold the last
/// valid output (STYLE.md §5).
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum FsmError {
    /// A setting is out of its valid range (or not finite).
    #[error("invalid setting `{field}`: {reason}")]
    InvalidSetting {
        /// Field name as in the settings struct (dotted for nested settings).
        field: &'static str,
        /// Why it is invalid.
        reason: &'static str,
    },
    /// The time passed to an update is NaN or ±inf.
    #[error("time is not finite")]
    NonFiniteTime,
    /// The time passed to [`crate::Fsm::update`] is earlier than the previous update's.
    #[error("time went backwards: {t} s after {last} s")]
    TimeWentBackwards {
        /// The rejected time (s).
        t: f64,
        /// The last accepted time (s).
        last: f64,
    },
    /// The time passed to [`crate::Fsm::update`] is before the gait's start time.
    #[error("time {t} s is before the gait start time {start} s")]
    BeforeStart {
        /// The rejected time (s).
        t: f64,
        /// [`crate::GaitSettings::start_time`] (s).
        start: f64,
    },
    /// A time step is NaN, ±inf or ≤ 0.
    #[error("time step is not finite and positive")]
    InvalidTimeStep,
    /// An input vector or scalar (named) contains NaN or ±inf.
    #[error("input `{0}` is not finite")]
    NonFiniteInput(&'static str),
    /// A swing trajectory was asked for with liftoff not strictly before touchdown.
    #[error("swing interval is empty: liftoff {t0} s, touchdown {tf} s")]
    EmptySwingInterval {
        /// Liftoff time (s).
        t0: f64,
        /// Touchdown time (s).
        tf: f64,
    },
}

/// Check that `value` is finite and strictly positive.
pub(crate) fn positive(value: f64, field: &'static str) -> Result<(), FsmError> {
    if value.is_finite() && value > 0.0 { Ok(()) } else { Err(FsmError::InvalidSetting { field, reason: "must be finite and > 0" }) }
}

/// Check that `value` is finite and ≥ 0.
pub(crate) fn non_negative(value: f64, field: &'static str) -> Result<(), FsmError> {
    if value.is_finite() && value >= 0.0 { Ok(()) } else { Err(FsmError::InvalidSetting { field, reason: "must be finite and >= 0" }) }
}

/// Check that `value` is finite.
pub(crate) fn finite(value: f64, field: &'static str) -> Result<(), FsmError> {
    if value.is_finite() { Ok(()) } else { Err(FsmError::InvalidSetting { field, reason: "must be finite" }) }
}

/// Check that `[lo, hi]` is a finite, non-empty interval.
pub(crate) fn interval(range: [f64; 2], field: &'static str) -> Result<(), FsmError> {
    if range[0].is_finite() && range[1].is_finite() && range[0] <= range[1] {
        Ok(())
    } else {
        Err(FsmError::InvalidSetting { field, reason: "must be a finite interval [lo, hi] with lo <= hi" })
    }
}
