//! SLIP pelvis target for the stance-leg objective (paper eq. 13; controller-spec §1.4).

use nalgebra::Vector3;
use serde::Deserialize;

use crate::Side;
use crate::error::{FsmError, finite, non_negative, positive};

/// Which output the SLIP objective tracks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SlipTargetKind {
    /// The paper: leg length (pelvis to stance toe distance) held at the rest length L by a
    /// spring-damper (Kp, Kd). Default.
    #[default]
    LegLength,
    /// The authors' code: pelvis minus stance toe origin in the yaw frame at (0, ∓0.1, L0)
    /// ([`slip_pelvis_target`]).
    PelvisRelativeToToe,
}

/// Settings of the SLIP objective. The controller (`osc`) uses the gains; this crate provides
/// the targets.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SlipSettings {
    /// Rest length L (m). Default 0.85 (the prototype found ≈ 0.89 m standing on our model).
    pub rest_length: f64,
    /// Stiffness gain Kp of eq. 13 (1/s²). Default 65 (paper Table I).
    pub kp: f64,
    /// Damping gain Kd of eq. 13 (1/s). Default 5 (paper Table I).
    pub kd: f64,
    /// Output kind. Default [`SlipTargetKind::LegLength`].
    pub target: SlipTargetKind,
    /// Lateral offset of the pelvis from the stance toe for
    /// [`SlipTargetKind::PelvisRelativeToToe`] (m). Default 0.1.
    pub lateral_offset: f64,
}

impl Default for SlipSettings {
    fn default() -> Self {
        Self { rest_length: 0.85, kp: 65.0, kd: 5.0, target: SlipTargetKind::LegLength, lateral_offset: 0.1 }
    }
}

impl SlipSettings {
    /// Check: rest length > 0, gains ≥ 0, offset finite.
    ///
    /// # Errors
    /// [`FsmError::InvalidSetting`] naming the first bad field.
    pub fn validate(&self) -> Result<(), FsmError> {
        positive(self.rest_length, "slip.rest_length")?;
        non_negative(self.kp, "slip.kp")?;
        non_negative(self.kd, "slip.kd")?;
        finite(self.lateral_offset, "slip.lateral_offset")
    }
}

/// Target leg length of eq. 13 (m): the rest length L, with target rate 0.
#[must_use]
pub fn slip_length_target(settings: &SlipSettings) -> f64 {
    settings.rest_length
}

/// Target of pelvis origin minus stance toe origin in the yaw frame (m): (0, ∓d, L0), − in left
/// stance (pelvis to the right of the left foot), + in right stance; target velocity 0. Omits
/// the authors' sub-millimetre gravity drift at the end of the stance.
#[must_use]
pub fn slip_pelvis_target(stance: Side, settings: &SlipSettings) -> Vector3<f64> {
    Vector3::new(0.0, -stance.lateral_sign() * settings.lateral_offset, settings.rest_length)
}
