//! Errors (construction, settings) and per-step status values (filter outcomes).

/// Error building an estimator or loading its settings.
#[derive(Debug, thiserror::Error)]
pub enum EstimatorError {
    /// A setting is out of its valid range.
    #[error("invalid setting `{field}`: {reason}")]
    InvalidSetting {
        /// Field name as in [`crate::EkfSettings`].
        field: &'static str,
        /// Why it is invalid.
        reason: &'static str,
    },
    /// The TOML text could not be parsed into settings.
    #[error("cannot parse estimator settings: {0}")]
    Toml(#[from] toml::de::Error),
}

/// What was wrong with an IMU sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImuFault {
    /// Gyro reading contains NaN or ±inf.
    NonFiniteGyro,
    /// Accelerometer reading contains NaN or ±inf.
    NonFiniteAccel,
    /// |ω| exceeds `EkfSettings::max_gyro`.
    GyroOutOfRange,
    /// |a| exceeds `EkfSettings::max_accel`.
    AccelOutOfRange,
}

/// What was wrong with a time step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DtFault {
    /// dt is NaN or ±inf.
    NonFinite,
    /// dt ≤ 0.
    NonPositive,
    /// dt > `EkfSettings::max_dt` (one propagation), or > `EkfSettings::max_gap` (a step of
    /// the estimator).
    TooLarge,
}

/// What was wrong with a contact (leg-kinematics) measurement.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeasurementFault {
    /// `p_rel` of this foot contains NaN or ±inf.
    NonFinitePosition(usize),
    /// |p_rel| exceeds `EkfSettings::max_contact_distance`.
    OutOfRange(usize),
    /// The covariance of this foot contains NaN or ±inf.
    NonFiniteCovariance(usize),
    /// The covariance of this foot has a negative diagonal entry.
    NegativeVariance(usize),
}

/// What was wrong with a reset pose.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PoseFault {
    /// The quaternion's norm differs from 1 by more than 1e-6.
    NonUnitQuaternion,
    /// A position, velocity or quaternion entry is NaN or ±inf.
    NonFinite,
}

/// Outcome of one filter step. On anything but `Ok` the filter state is unchanged
/// (bit-identical to before the call).
#[must_use = "a rejected step leaves the filter unchanged; check the status"]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EkfStatus {
    /// The step was applied.
    Ok,
    /// The IMU sample was rejected.
    RejectedImu(ImuFault),
    /// The time step was rejected.
    RejectedDt(DtFault),
    /// A contact measurement was rejected (the whole correction is skipped).
    RejectedMeasurement(MeasurementFault),
    /// A reset pose was rejected.
    RejectedPose(PoseFault),
    /// The innovation covariance was not positive definite, or the result was not finite.
    NumericalFailure,
}
