//! [`LoggerSettings`]: plain data with `Default` and `validate()` (as in the other crates: public
//! fields and struct-update syntax instead of a builder derive).

use std::time::Duration;

use crate::LogError;

/// Settings of a logger. Every field has a default suited to a 1 kHz loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoggerSettings {
    /// Capacity of each channel's preallocated queue (records). A full queue drops the record
    /// and counts it. Default 4096 (≈ 4 s of a 1 kHz loop).
    pub capacity: usize,
    /// Close the current MCAP chunk and flush it to the OS after this many written messages.
    /// Bounds what a killed process loses (besides what is still queued). Default 250.
    pub flush_every: usize,
    /// Also close and flush the current chunk when it is this old. Default 100 ms.
    pub flush_interval: Duration,
    /// How long the writer thread sleeps when every queue is empty. The tick never wakes the
    /// writer (no syscall on the hot path); this is the writer's polling period. Default 1 ms.
    pub poll_interval: Duration,
    /// Target size of an MCAP chunk before it is closed regardless of `flush_every` (bytes,
    /// uncompressed). Default 1 MiB.
    pub chunk_size: u64,
}

impl Default for LoggerSettings {
    fn default() -> Self {
        Self {
            capacity: 4096,
            flush_every: 250,
            flush_interval: Duration::from_millis(100),
            poll_interval: Duration::from_millis(1),
            chunk_size: 1 << 20,
        }
    }
}

impl LoggerSettings {
    /// Checks ranges: `capacity`, `flush_every`, `chunk_size` > 0; `flush_interval` and
    /// `poll_interval` non-zero.
    ///
    /// # Errors
    /// [`LogError::InvalidSetting`] naming the first bad field.
    pub fn validate(&self) -> Result<(), LogError> {
        let bad = |ok: bool, name: &'static str| if ok { Ok(()) } else { Err(LogError::InvalidSetting(name)) };
        bad(self.capacity > 0, "capacity")?;
        bad(self.flush_every > 0, "flush_every")?;
        bad(!self.flush_interval.is_zero(), "flush_interval")?;
        bad(!self.poll_interval.is_zero(), "poll_interval")?;
        bad(self.chunk_size > 0, "chunk_size")
    }
}
