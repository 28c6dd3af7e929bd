//! Reference generators for the OSC objectives: pure functions of time, measured kinematics
//! (plain vectors) and the command. Frames: "yaw frame" = world rotated about z by the pelvis
//! yaw (yaw = atan2 of the pelvis x-axis), origin at the pelvis unless stated.

mod command;
mod heading;
mod raibert;
mod slip;
mod swing;
mod toe;

pub use command::{Command, CommandFilter, CommandFilterSettings, CommandRejection};
pub use heading::{HeadingReference, HeadingSettings, HeadingTarget, yaw_of};
pub use raibert::{RaibertSettings, clamp_footstep, raibert_footstep};
pub use slip::{SlipSettings, SlipTargetKind, slip_length_target, slip_pelvis_target};
pub use swing::{SwingEndCondition, SwingSample, SwingSettings, SwingTrajectory};
pub use toe::{ToeSettings, toe_target, toe_target_rate};

use serde::Deserialize;

use crate::FsmError;

/// Settings of all reference generators (the `[references]` table).
#[derive(Clone, Copy, Debug, PartialEq, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReferenceSettings {
    /// Footstep placement (eq. 15).
    pub raibert: RaibertSettings,
    /// Swing-foot spline.
    pub swing: SwingSettings,
    /// SLIP pelvis target (eq. 13).
    pub slip: SlipSettings,
    /// Heading target.
    pub heading: HeadingSettings,
    /// Command rate limit and low-pass.
    pub command: CommandFilterSettings,
    /// Toe target (sole parallel to the ground).
    pub toe: ToeSettings,
}

impl ReferenceSettings {
    /// Validate every part.
    ///
    /// # Errors
    /// [`FsmError::InvalidSetting`] naming the first bad field.
    pub fn validate(&self) -> Result<(), FsmError> {
        self.raibert.validate()?;
        self.swing.validate()?;
        self.slip.validate()?;
        self.heading.validate()?;
        self.toe.validate()?;
        self.command.validate()
    }
}
