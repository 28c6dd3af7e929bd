#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

mod encoder;
mod error;
mod json;
mod logger;
mod record;
mod settings;
mod writer;

pub use encoder::{AttachmentSpec, ChannelSpec, Emit, Encoder, JsonEncoder, Tap, string_message};
pub use error::LogError;
pub use json::{JsonObject, write_f64, write_f64s};
pub use logger::{Channel, LogStats, Logger, LoggerBuilder, MultiLogger};
pub use record::LogRecord;
pub use settings::LoggerSettings;
pub use writer::ChannelStats;
