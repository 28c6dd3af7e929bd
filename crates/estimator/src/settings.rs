//! Plain-data settings for [`crate::Iekf`] and [`crate::ContactDetector`].
//!
//! Defaults are the authors' values (controller-spec §5, DAIRLab `cassie_state_estimator.cc`).
//! A builder derive (STYLE.md §4) is not used: only `serde`/`toml` may be added to this crate,
//! so settings are a struct with public fields, `Default`, struct-update syntax and [`EkfSettings::validate`].

use serde::Deserialize;

use crate::EstimatorError;

/// How the sensed contact flag is combined with the gait FSM's expected contact.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ContactFusion {
    /// Use the spring-deflection test only (the authors' EKF input). Default.
    #[default]
    SensedOnly,
    /// In contact only if sensed AND expected by the FSM.
    SensedAndExpected,
    /// In contact if sensed OR expected by the FSM.
    SensedOrExpected,
}

/// Contact detection from spring deflections (rad; compression is negative).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ContactSettings {
    /// Knee-spring deflection below which the foot may be in contact (rad). Default −0.015.
    pub knee_threshold: f64,
    /// Heel-spring deflection below which the foot may be in contact (rad). Default −0.01.
    pub heel_threshold: f64,
    /// Hysteresis (rad, ≥ 0): once in contact, the foot is released only when a deflection
    /// rises above its threshold + this margin. Default 0 (the authors' behaviour, no hysteresis).
    pub release_margin: f64,
    /// Minimum number of ticks a contact state is held before it may change. Default 0.
    pub min_dwell_ticks: u32,
    /// Fusion with the FSM's expected contact. Default [`ContactFusion::SensedOnly`].
    pub fusion: ContactFusion,
}

impl Default for ContactSettings {
    fn default() -> Self {
        Self { knee_threshold: -0.015, heel_threshold: -0.01, release_margin: 0.0, min_dwell_ticks: 0, fusion: ContactFusion::SensedOnly }
    }
}

/// Settings of the right-invariant EKF. Noise values are continuous-time standard deviations
/// (the discrete covariance is std²·dt per step), the P0 entries are variances.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EkfSettings {
    /// Gyro white-noise std (rad/s/√Hz). Default 0.002.
    pub gyro_noise_std: f64,
    /// Accelerometer white-noise std (m/s²/√Hz). Default 0.04.
    pub accel_noise_std: f64,
    /// Gyro-bias random-walk std (rad/s²/√Hz). Default 0.001.
    pub gyro_bias_noise_std: f64,
    /// Accelerometer-bias random-walk std (m/s³/√Hz). Default 0.001.
    pub accel_bias_noise_std: f64,
    /// Contact-point velocity noise std (m/s/√Hz, isotropic so frame-free). Default 0.05.
    pub contact_noise_std: f64,
    /// Initial rotation-error variance (rad²), per axis. Default 1e-4.
    pub p0_rotation: f64,
    /// Initial velocity-error variance ((m/s)²). Default 1e-2.
    pub p0_velocity: f64,
    /// Initial position-error variance (m²). Default 1e-4.
    pub p0_position: f64,
    /// Initial gyro-bias variance ((rad/s)²). Default 1e-4.
    pub p0_gyro_bias: f64,
    /// Initial accelerometer-bias variance ((m/s²)²). Default 1e-2.
    pub p0_accel_bias: f64,
    /// Gravity in world (m/s²). Default (0, 0, −9.81).
    pub gravity: [f64; 3],
    /// Largest time step of one propagation (s). Default 0.005.
    pub max_dt: f64,
    /// Largest gap between samples that [`crate::StateEstimator::step`] bridges (s): a sample
    /// more than `max_dt` after the previous one (lost packets) is propagated to on the previous
    /// IMU sample, held over the gap in steps of at most `max_dt`, then corrected as usual
    /// (status `BridgedGap`). A longer gap is rejected and the state held. Holding the state
    /// over a gap of lost packets left the filter 6 cm behind a robot running at 2.5 m/s after
    /// three 9 ms gaps, and its height 15 cm low (docs/experiments.md, "Lost packets and the
    /// estimate"). `max_dt` (or less) turns bridging off. Default 0.05.
    pub max_gap: f64,
    /// Largest accepted |ω| (rad/s). Default 35.
    pub max_gyro: f64,
    /// Largest accepted |a| (m/s²). Default 160.
    pub max_accel: f64,
    /// Largest accepted |p_rel| of a contact measurement (m). Default 1.5.
    pub max_contact_distance: f64,
    /// IMU position in the pelvis frame (m). Default (0.03155, 0, −0.07996).
    pub imu_position_in_pelvis: [f64; 3],
    /// IMU orientation in the pelvis frame, unit quaternion (w, x, y, z). Default identity.
    pub imu_rotation_in_pelvis: [f64; 4],
    /// Subtract the estimated gyro bias from the angular velocity in the output. Default true
    /// (the authors output the raw gyro).
    pub output_bias_corrected_gyro: bool,
    /// Flat-ground prior (not in the authors' filter; 0 = off, the default): on touchdown, the new
    /// contact point's world height is measured as `ground_height` with this std (m). Height is
    /// unobservable from IMU + leg kinematics alone; on known flat ground this bounds its drift
    /// (the rear point is not stationary during stance: the foot rolls and the heel lifts).
    pub ground_height_std: f64,
    /// World height of the rear contact point when the foot is on the ground (m). Default 0.
    pub ground_height: f64,
    /// The filter keeps its state in a frame whose origin follows the robot (m, horizontal; 0 =
    /// a fixed frame at the world origin): when the IMU is this far from the frame's origin, the
    /// origin moves under it, the covariance transformed exactly (see [`crate::Iekf::recenter`]).
    /// Far from the origin the rotation error's lever on position grows with the distance
    /// walked, and the flat-ground prior (whose rotation column is left out) lets the height
    /// drift: 35 mm RMS after 237 m at 2.5 m/s with a fixed frame (docs/experiments.md,
    /// "Estimator height drift"). Outputs are in the world frame either way. Default 1.
    pub recenter_distance: f64,
    /// Apply the flat-ground prior in a frame whose origin is under the new contact (true), where
    /// the left-out rotation column [d̂_y, −d̂_x, 0] is exactly zero, instead of in the filter's
    /// current frame (false), where it is the contact's horizontal distance from the origin.
    /// That distance runs up to `recenter_distance` and back at the recentering rate, and the
    /// prior's correction of the velocity with it: at 2.5 m/s the velocity error then beat at
    /// the difference of the recentering (2.4 Hz) and step (3.2 Hz) rates. The filter's frame
    /// stays at the contact afterwards. Default false.
    pub ground_prior_at_contact: bool,
    /// Contact detection.
    pub contact: ContactSettings,
}

impl Default for EkfSettings {
    fn default() -> Self {
        Self {
            gyro_noise_std: 0.002,
            accel_noise_std: 0.04,
            gyro_bias_noise_std: 0.001,
            accel_bias_noise_std: 0.001,
            contact_noise_std: 0.05,
            p0_rotation: 1e-4,
            p0_velocity: 1e-2,
            p0_position: 1e-4,
            p0_gyro_bias: 1e-4,
            p0_accel_bias: 1e-2,
            gravity: [0.0, 0.0, -9.81],
            max_dt: 0.005,
            max_gap: 0.05,
            max_gyro: 35.0,
            max_accel: 160.0,
            max_contact_distance: 1.5,
            imu_position_in_pelvis: [0.03155, 0.0, -0.07996],
            imu_rotation_in_pelvis: [1.0, 0.0, 0.0, 0.0],
            output_bias_corrected_gyro: true,
            ground_height_std: 0.0,
            ground_height: 0.0,
            recenter_distance: 1.0,
            ground_prior_at_contact: false,
            contact: ContactSettings::default(),
        }
    }
}

fn check(ok: bool, field: &'static str, reason: &'static str) -> Result<(), EstimatorError> {
    if ok { Ok(()) } else { Err(EstimatorError::InvalidSetting { field, reason }) }
}

impl EkfSettings {
    /// Parse settings from a TOML table; missing fields take their defaults.
    ///
    /// # Example
    /// ```
    /// let s = estimator::EkfSettings::from_toml_str("max_dt = 0.002\n[contact]\nfusion = \"sensed_or_expected\"")?;
    /// assert_eq!(s.max_dt, 0.002);
    /// # Ok::<(), estimator::EstimatorError>(())
    /// ```
    pub fn from_toml_str(text: &str) -> Result<Self, EstimatorError> {
        let s: Self = toml::from_str(text)?;
        s.validate()?;
        Ok(s)
    }

    /// Check every field's range.
    pub fn validate(&self) -> Result<(), EstimatorError> {
        let nonneg = |x: f64| x.is_finite() && x >= 0.0;
        let pos = |x: f64| x.is_finite() && x > 0.0;
        check(nonneg(self.gyro_noise_std), "gyro_noise_std", "must be finite and >= 0")?;
        check(nonneg(self.accel_noise_std), "accel_noise_std", "must be finite and >= 0")?;
        check(nonneg(self.gyro_bias_noise_std), "gyro_bias_noise_std", "must be finite and >= 0")?;
        check(nonneg(self.accel_bias_noise_std), "accel_bias_noise_std", "must be finite and >= 0")?;
        check(nonneg(self.contact_noise_std), "contact_noise_std", "must be finite and >= 0")?;
        check(pos(self.p0_rotation), "p0_rotation", "must be finite and > 0")?;
        check(pos(self.p0_velocity), "p0_velocity", "must be finite and > 0")?;
        check(pos(self.p0_position), "p0_position", "must be finite and > 0")?;
        check(pos(self.p0_gyro_bias), "p0_gyro_bias", "must be finite and > 0")?;
        check(pos(self.p0_accel_bias), "p0_accel_bias", "must be finite and > 0")?;
        check(self.gravity.iter().all(|g| g.is_finite()), "gravity", "must be finite")?;
        check(pos(self.max_dt), "max_dt", "must be finite and > 0")?;
        check(pos(self.max_gap), "max_gap", "must be finite and > 0 (<= max_dt: no bridging)")?;
        check(pos(self.max_gyro), "max_gyro", "must be finite and > 0")?;
        check(pos(self.max_accel), "max_accel", "must be finite and > 0")?;
        check(pos(self.max_contact_distance), "max_contact_distance", "must be finite and > 0")?;
        check(nonneg(self.ground_height_std), "ground_height_std", "must be finite and >= 0 (0 = off)")?;
        check(self.ground_height.is_finite(), "ground_height", "must be finite")?;
        check(nonneg(self.recenter_distance), "recenter_distance", "must be finite and >= 0 (0 = off)")?;
        check(self.imu_position_in_pelvis.iter().all(|x| x.is_finite()), "imu_position_in_pelvis", "must be finite")?;
        let q = &self.imu_rotation_in_pelvis;
        let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
        check((n - 1.0).abs() < 1e-6, "imu_rotation_in_pelvis", "must be a unit quaternion (w, x, y, z)")?;
        self.contact.validate()
    }
}

impl ContactSettings {
    /// Check every field's range (errors name the fields as in `[ekf.contact]`).
    pub fn validate(&self) -> Result<(), EstimatorError> {
        self.validate_as(["contact.knee_threshold", "contact.heel_threshold", "contact.release_margin"])
    }

    /// [`ContactSettings::validate`] with the names the errors give the knee threshold, heel
    /// threshold and release margin (the table they were read from).
    pub(crate) fn validate_as(&self, fields: [&'static str; 3]) -> Result<(), EstimatorError> {
        check(self.knee_threshold.is_finite(), fields[0], "must be finite")?;
        check(self.heel_threshold.is_finite(), fields[1], "must be finite")?;
        check(self.release_margin.is_finite() && self.release_margin >= 0.0, fields[2], "must be finite and >= 0")
    }
}
