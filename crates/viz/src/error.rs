//! Typed errors of the visualisation channels.

/// Errors from building the encoder or starting the live server.
#[derive(Debug, thiserror::Error)]
pub enum VizError {
    /// The shipped model could not be built or its URDF parsed.
    #[error("model: {0}")]
    Model(String),
    /// The URDF names a link the kinematic model lacks (or the other way round).
    #[error("link `{0}` of the URDF is not a frame of the model")]
    UnknownLink(String),
    /// A live setting is out of range.
    #[error("invalid live setting `{0}`")]
    InvalidSetting(&'static str),
    /// The WebSocket server could not start (e.g. the port is taken).
    #[error("live server on 127.0.0.1:{port}: {reason}")]
    Server {
        /// The port asked for.
        port: u16,
        /// What went wrong.
        reason: String,
    },
}

impl From<VizError> for mcap_log::LogError {
    fn from(e: VizError) -> Self {
        mcap_log::LogError::Tap(e.to_string())
    }
}
