//! Heading (pelvis orientation) target (controller-spec §1.7).

use nalgebra::{UnitQuaternion, Vector3};
use serde::Deserialize;

use crate::error::{FsmError, non_negative};

/// Settings of [`HeadingReference`].
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HeadingSettings {
    /// Look-ahead (s): the target yaw is the current yaw + yaw_rate·this. Default 0.1.
    pub lookahead: f64,
}

impl Default for HeadingSettings {
    fn default() -> Self {
        Self { lookahead: 0.1 }
    }
}

impl HeadingSettings {
    /// Check: look-ahead finite and ≥ 0.
    ///
    /// # Errors
    /// [`FsmError::InvalidSetting`].
    pub fn validate(&self) -> Result<(), FsmError> {
        non_negative(self.lookahead, "heading.lookahead")
    }
}

/// Target of the pelvis orientation objective.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeadingTarget {
    /// Desired pelvis orientation, world frame: pure yaw (roll and pitch 0).
    pub orientation: UnitQuaternion<f64>,
    /// Desired angular velocity in world (rad/s): (0, 0, yaw_rate).
    pub angular_velocity: Vector3<f64>,
    /// The yaw of `orientation` (rad).
    pub yaw: f64,
}

/// Pelvis yaw (rad): atan2 of the pelvis x-axis expressed in world (0 if it is vertical).
#[must_use]
pub fn yaw_of(pelvis: &UnitQuaternion<f64>) -> f64 {
    let x = pelvis * Vector3::x();
    if x.x == 0.0 && x.y == 0.0 { 0.0 } else { x.y.atan2(x.x) }
}

/// Heading reference: the current pelvis yaw rotated ahead by yaw_rate·look-ahead.
///
/// The authors first-order-hold from the current yaw to that rotated yaw over [t, t + 0.1] and
/// evaluate the hold at t, so their orientation target is the current yaw; with their yaw
/// Kp = 0 only ω_des matters, which is the same here.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct HeadingReference {
    settings: HeadingSettings,
}

impl HeadingReference {
    /// A heading reference.
    ///
    /// # Errors
    /// [`FsmError::InvalidSetting`] if `settings.validate()` fails.
    pub fn new(settings: HeadingSettings) -> Result<Self, FsmError> {
        settings.validate()?;
        Ok(Self { settings })
    }

    /// Target for the measured `pelvis` orientation (world) and commanded `yaw_rate` (rad/s).
    ///
    /// # Errors
    /// [`FsmError::NonFiniteInput`] if the quaternion or the yaw rate is not finite.
    pub fn target(&self, pelvis: &UnitQuaternion<f64>, yaw_rate: f64) -> Result<HeadingTarget, FsmError> {
        if !pelvis.coords.iter().all(|c| c.is_finite()) {
            return Err(FsmError::NonFiniteInput("pelvis orientation"));
        }
        if !yaw_rate.is_finite() {
            return Err(FsmError::NonFiniteInput("yaw_rate"));
        }
        let yaw = yaw_of(pelvis) + yaw_rate * self.settings.lookahead;
        Ok(HeadingTarget {
            orientation: UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
            angular_velocity: Vector3::new(0.0, 0.0, yaw_rate),
            yaw,
        })
    }
}
