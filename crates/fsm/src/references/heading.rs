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
    /// Hold a heading integrated from the commanded yaw rate ([`HeadingReference::held_target`])
    /// instead of following the pelvis's own yaw (the authors' code, where only the yaw rate is
    /// fed back and the heading drifts). Takes effect with a yaw Kp in the `pelvis_rot`
    /// objective. Default false.
    pub hold: bool,
    /// With `hold`: the held heading stays within this of the pelvis yaw (rad), so that a turn
    /// the robot cannot follow does not wind up. Default 0.3.
    pub max_hold_error: f64,
}

impl Default for HeadingSettings {
    fn default() -> Self {
        Self { lookahead: 0.1, hold: false, max_hold_error: 0.3 }
    }
}

impl HeadingSettings {
    /// Check: look-ahead and max_hold_error finite and ≥ 0.
    ///
    /// # Errors
    /// [`FsmError::InvalidSetting`].
    pub fn validate(&self) -> Result<(), FsmError> {
        non_negative(self.lookahead, "heading.lookahead")?;
        non_negative(self.max_hold_error, "heading.max_hold_error")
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

    /// Target for a held heading: `held` (rad, world; NaN: start from the pelvis yaw) advances by
    /// `yaw_rate`·`dt` and is kept within `max_hold_error` of the pelvis yaw (the difference
    /// wrapped to (−π, π]); the target orientation is the held heading, its angular velocity
    /// (0, 0, yaw_rate). Updates `held`.
    ///
    /// # Errors
    /// [`FsmError::NonFiniteInput`] if the quaternion, the yaw rate or `dt` is not finite.
    pub fn held_target(&self, pelvis: &UnitQuaternion<f64>, yaw_rate: f64, dt: f64, held: &mut f64) -> Result<HeadingTarget, FsmError> {
        let current = self.target(pelvis, yaw_rate)?;
        if !dt.is_finite() {
            return Err(FsmError::NonFiniteInput("dt"));
        }
        let yaw = yaw_of(pelvis);
        let next = if held.is_finite() { *held + yaw_rate * dt } else { yaw };
        let error = wrap_angle(next - yaw).clamp(-self.settings.max_hold_error, self.settings.max_hold_error);
        *held = yaw + error;
        Ok(HeadingTarget { orientation: UnitQuaternion::from_axis_angle(&Vector3::z_axis(), *held), yaw: *held, ..current })
    }
}

/// `a` wrapped to (−π, π] (rad).
fn wrap_angle(a: f64) -> f64 {
    let w = a.rem_euclid(std::f64::consts::TAU);
    if w > std::f64::consts::PI { w - std::f64::consts::TAU } else { w }
}
