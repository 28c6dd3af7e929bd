//! The per-robot settings file (`--robot-config`, shipped as `config/robot.toml`): facts that
//! differ between two Cassies of the same model, today the joint encoders' calibration offsets.
//!
//! ```toml
//! # q_model = q_measured + offset (rad), 16 values in the model's joint order
//! joint_offsets = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
//!                  0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
//! ```
//! A missing `joint_offsets` means zeros; a wrong length, a non-finite value (TOML `nan`, `inf`),
//! |offset| > 0.3 rad or a non-zero heel-spring entry is refused with the joint named
//! ([`cassie_io::JointOffsetError`]). Unknown keys are refused too (a typo must not pass).

use cassie_io::{JointOffsetError, JointOffsets};
use serde::Deserialize;
use std::path::Path;

/// The parsed file.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RobotSettings {
    /// Joint calibration offsets (rad), model order. Default: zeros.
    pub joint_offsets: JointOffsets,
}

/// Why the file was refused.
#[derive(Debug, thiserror::Error)]
pub enum RobotConfigError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The path.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Not TOML, a wrong type or an unknown key.
    #[error("robot settings: {0}")]
    Toml(#[from] toml::de::Error),
    /// The offsets are not valid.
    #[error("robot settings: {0}")]
    Offsets(#[from] JointOffsetError),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    joint_offsets: Option<Vec<f64>>,
}

impl RobotSettings {
    /// Parses the file's text.
    pub fn from_toml_str(text: &str) -> Result<Self, RobotConfigError> {
        let f: File = toml::from_str(text)?;
        let joint_offsets = match f.joint_offsets {
            Some(v) => JointOffsets::new(&v)?,
            None => JointOffsets::ZERO,
        };
        Ok(Self { joint_offsets })
    }

    /// Reads and parses `path`.
    pub fn from_file(path: &Path) -> Result<Self, RobotConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| RobotConfigError::Io { path: path.display().to_string(), source })?;
        Self::from_toml_str(&text)
    }
}
