//! Typed errors of the logger's operations.

use std::path::PathBuf;

/// Errors from creating, running or finishing a logger. Logging itself never fails: a record
/// that cannot be queued is dropped and counted ([`crate::Channel::log`] returns `false`).
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    /// A [`crate::LoggerSettings`] field is out of range.
    #[error("invalid logger setting `{0}`")]
    InvalidSetting(&'static str),
    /// Two record types share a topic.
    #[error("topic `{0}` registered twice")]
    DuplicateTopic(String),
    /// A [`crate::Tap`] could not serve a channel (e.g. the live server refused it).
    #[error("tap: {0}")]
    Tap(String),
    /// The log file could not be created.
    #[error("cannot create log file {path}: {source}")]
    Create {
        /// The path given to the logger.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// Writing MCAP records failed (disk full, I/O error). The writer thread stops at the first
    /// error; later records are counted as dropped.
    #[error("MCAP write failed: {0}")]
    Mcap(#[from] mcap::McapError),
    /// The writer thread could not be spawned.
    #[error("cannot spawn the writer thread: {0}")]
    Spawn(std::io::Error),
    /// The writer thread panicked.
    #[error("the writer thread panicked")]
    WriterPanicked,
}
