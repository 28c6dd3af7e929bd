//! Raibert footstep placement (paper eq. 15; controller-spec §1.5).

use nalgebra::{Vector2, Vector3};
use serde::Deserialize;

use crate::Side;
use crate::error::{FsmError, finite, interval, non_negative};

/// Settings of [`raibert_footstep`]. Lengths in m, in the pelvis yaw frame.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RaibertSettings {
    /// Feedback gains (k_x, k_y) (s). Default (0.3, 0.6), paper Table I; the authors' code uses
    /// (0.01, 0.3) (`RaibertSettings::authors`), which barely responds to the sagittal command.
    pub gains: [f64; 2],
    /// Stance duration in the neutral-point term ½·T·v (s). Default 0.30.
    pub stance_duration: f64,
    /// Lateral offset added per foot, + for left, − for right (m). Default 0.04.
    pub lateral_offset: f64,
    /// Sagittal offset added to x (m). Default 0.
    pub sagittal_offset: f64,
    /// Target height of the foot relative to the pelvis (m). Default −0.875 = −(L0 + 0.025).
    pub z: f64,
    /// Clamp of x (m). Default [−0.4, 0.4].
    pub x_limits: [f64; 2],
    /// Clamp of y for the left foot (m); the right foot uses the mirror [−hi, −lo].
    /// Default [0.04, 0.2].
    pub y_limits_left: [f64; 2],
}

impl Default for RaibertSettings {
    fn default() -> Self {
        Self {
            gains: [0.3, 0.6],
            stance_duration: 0.30,
            lateral_offset: 0.04,
            sagittal_offset: 0.0,
            z: -0.875,
            x_limits: [-0.4, 0.4],
            y_limits_left: [0.04, 0.2],
        }
    }
}

impl RaibertSettings {
    /// The authors' code: gains (0.01, 0.3) (`FootstepKd`), the rest as default.
    #[must_use]
    pub fn authors() -> Self {
        Self { gains: [0.01, 0.3], ..Self::default() }
    }

    /// Check: gains and stance duration finite and ≥ 0, offsets and z finite, limits intervals.
    ///
    /// # Errors
    /// [`FsmError::InvalidSetting`] naming the first bad field.
    pub fn validate(&self) -> Result<(), FsmError> {
        non_negative(self.gains[0], "raibert.gains")?;
        non_negative(self.gains[1], "raibert.gains")?;
        non_negative(self.stance_duration, "raibert.stance_duration")?;
        finite(self.lateral_offset, "raibert.lateral_offset")?;
        finite(self.sagittal_offset, "raibert.sagittal_offset")?;
        finite(self.z, "raibert.z")?;
        interval(self.x_limits, "raibert.x_limits")?;
        interval(self.y_limits_left, "raibert.y_limits_left")
    }

    /// The y clamp of `side` (m).
    #[must_use]
    pub fn y_limits(&self, side: Side) -> [f64; 2] {
        match side {
            Side::Left => self.y_limits_left,
            Side::Right => [-self.y_limits_left[1], -self.y_limits_left[0]],
        }
    }
}

/// Clamp the x and y of a foot target relative to the pelvis (yaw frame) to the footstep box
/// of `side`; z unchanged. Applied to the footstep and to the swing mid knot.
#[must_use]
pub fn clamp_footstep(p: &Vector3<f64>, side: Side, settings: &RaibertSettings) -> Vector3<f64> {
    let [xl, xh] = settings.x_limits;
    let [yl, yh] = settings.y_limits(side);
    Vector3::new(p.x.clamp(xl, xh), p.y.clamp(yl, yh), p.z)
}

/// Footstep target of the `side` foot relative to the pelvis origin, in the pelvis yaw frame (m)
/// (paper eq. 15):
///
/// p_xy = ½·T_s·Rᵀv + K(Rᵀv − v_des) + (sagittal offset, ±lateral offset),  p_z = `settings.z`,
///
/// then clamped by [`clamp_footstep`]. `v_world_xy` is the pelvis linear velocity in world (m/s),
/// `yaw` the pelvis yaw (rad), R = R_z(yaw), `v_des_body_xy` the commanded velocity in the yaw
/// frame (m/s), K = diag(`gains`). Non-finite inputs give non-finite (NaN) output; check inputs
/// upstream.
///
/// # Example
/// ```
/// use nalgebra::Vector2;
/// let s = fsm::RaibertSettings::default();
/// let p = fsm::raibert_footstep(&Vector2::zeros(), 0.0, &Vector2::zeros(), fsm::Side::Left, &s);
/// assert_eq!(p, nalgebra::Vector3::new(0.0, 0.04, -0.875));
/// ```
#[must_use]
pub fn raibert_footstep(
    v_world_xy: &Vector2<f64>,
    yaw: f64,
    v_des_body_xy: &Vector2<f64>,
    side: Side,
    settings: &RaibertSettings,
) -> Vector3<f64> {
    let (s, c) = yaw.sin_cos();
    // Rᵀv with R = R_z(yaw).
    let v = Vector2::new(c * v_world_xy.x + s * v_world_xy.y, -s * v_world_xy.x + c * v_world_xy.y);
    let k = settings.gains;
    let half_t = 0.5 * settings.stance_duration;
    let x = half_t * v.x + k[0] * (v.x - v_des_body_xy.x) + settings.sagittal_offset;
    let y = half_t * v.y + k[1] * (v.y - v_des_body_xy.y) + side.lateral_sign() * settings.lateral_offset;
    clamp_footstep(&Vector3::new(x, y, settings.z), side, settings)
}
