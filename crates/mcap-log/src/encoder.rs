//! Records that become several channels, and taps that see every message: [`Encoder`],
//! [`ChannelSpec`], [`Tap`]. Both run on the writer thread only, never in the tick.

use crate::{LogError, LogRecord};

/// One MCAP channel (and its schema) that an [`Encoder`] writes to.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChannelSpec {
    /// Topic, e.g. `"/tf"`. Unique within one log.
    pub topic: String,
    /// Schema name, e.g. `"foxglove.FrameTransforms"`.
    pub schema_name: String,
    /// Schema encoding: `"jsonschema"`, `"protobuf"` (a serialized `FileDescriptorSet`), or `""`.
    pub schema_encoding: String,
    /// The schema itself.
    pub schema: Vec<u8>,
    /// Message encoding: `"json"` or `"protobuf"`.
    pub message_encoding: String,
    /// Rare, state-like content (a robot description): a [`Tap`] re-sends the last message now
    /// and then so that a viewer connecting later still gets it.
    pub latched: bool,
}

impl ChannelSpec {
    /// The JSON channel of a [`LogRecord`] type.
    pub fn of_record<R: LogRecord>() -> Self {
        Self {
            topic: R::TOPIC.into(),
            schema_name: R::SCHEMA_NAME.into(),
            schema_encoding: "jsonschema".into(),
            schema: R::json_schema().as_bytes().to_vec(),
            message_encoding: "json".into(),
            latched: false,
        }
    }
}

/// Where an [`Encoder`] sends each message: `emit(channel index, message bytes)`.
pub type Emit<'a> = dyn FnMut(usize, &[u8]) -> Result<(), LogError> + 'a;

/// An MCAP attachment written once, next to the channels (e.g. the robot's URDF).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AttachmentSpec {
    /// File name, e.g. `"cassie.urdf"`.
    pub name: String,
    /// Media type, e.g. `"application/xml"`.
    pub media_type: String,
    /// Content.
    pub data: Vec<u8>,
}

/// Turns each record of `R` into messages on one or more channels. Runs on the writer thread, so
/// it may hold state (a kinematics model, buffers) and allocate; the tick only queues `R`.
pub trait Encoder<R>: Send + 'static {
    /// The channels, in the order of the index passed to `emit` in [`Encoder::encode`].
    fn channels(&self) -> Vec<ChannelSpec>;
    /// Attachments to write once (default none).
    fn attachments(&self) -> Vec<AttachmentSpec> {
        Vec::new()
    }
    /// Encodes one record logged at `log_time` (ns): calls `emit(channel index, message)` for each
    /// message (any number, on any of the channels).
    ///
    /// # Errors
    /// Whatever `emit` returns (a write error); an encoder itself should skip what it cannot
    /// encode rather than fail the log.
    fn encode(&mut self, record: &R, log_time: u64, emit: &mut Emit<'_>) -> Result<(), LogError>;
}

/// The default encoder: one JSON channel per [`LogRecord`] type ([`LogRecord::write_json`]).
pub struct JsonEncoder {
    buf: Vec<u8>,
}

impl JsonEncoder {
    /// A JSON encoder with a 4 KiB buffer (grown on the writer thread if a record needs more).
    pub fn new() -> Self {
        Self { buf: Vec::with_capacity(4096) }
    }
}

impl Default for JsonEncoder {
    fn default() -> Self {
        Self::new()
    }
}

impl<R: LogRecord> Encoder<R> for JsonEncoder {
    fn channels(&self) -> Vec<ChannelSpec> {
        vec![ChannelSpec::of_record::<R>()]
    }
    fn encode(&mut self, record: &R, _log_time: u64, emit: &mut Emit<'_>) -> Result<(), LogError> {
        self.buf.clear();
        record.write_json(&mut self.buf);
        emit(0, &self.buf)
    }
}

/// Sees every message the writer thread writes (e.g. a live WebSocket server), on the writer
/// thread: [`Tap::message`] must not block for long (queue or drop instead).
pub trait Tap: Send + 'static {
    /// Registers a channel; returns the tap's id for it.
    ///
    /// # Errors
    /// [`LogError::Tap`] when the channel cannot be served.
    fn add_channel(&mut self, spec: &ChannelSpec) -> Result<usize, LogError>;
    /// One message of channel `channel` (an id from [`Tap::add_channel`]), log time in ns.
    fn message(&mut self, channel: usize, log_time: u64, data: &[u8]);
    /// Called once per writer pass (about every poll interval), e.g. to re-send latched content.
    fn idle(&mut self) {}
}

/// A JSON message `{"data": text}` (the `std_msgs/String` shape Foxglove reads a robot
/// description from), `text` escaped, appended to `out`.
pub fn string_message(text: &str, out: &mut Vec<u8>) {
    out.extend_from_slice(b"{\"data\":");
    // Serialising a &str into a Vec cannot fail.
    let _ = serde_json::to_writer(&mut *out, text);
    out.push(b'}');
}
