//! The [`LogRecord`] trait: one fixed-size `Copy` record type per MCAP channel.

/// A record that can be logged from the control loop.
///
/// Records are plain `Copy` data (arrays of `f64`, enums as integers, no `Vec`/`String`): the
/// tick copies them into a preallocated queue and the writer thread serialises them to JSON
/// with [`LogRecord::write_json`]. One record type is one MCAP channel (topic + JSON schema).
///
/// # Example
/// ```
/// use mcap_log::{JsonObject, LogRecord};
///
/// #[derive(Clone, Copy)]
/// struct Tick { t: f64, q: [f64; 3] }
///
/// impl LogRecord for Tick {
///     const TOPIC: &'static str = "/controller/tick";
///     const SCHEMA_NAME: &'static str = "cassie.Tick";
///     fn json_schema() -> &'static str {
///         r#"{"type":"object","properties":{"t":{"type":"number"},
///             "q":{"type":"array","items":{"type":"number"}}}}"#
///     }
///     fn write_json(&self, out: &mut Vec<u8>) {
///         JsonObject::new(out).f64("t", self.t).f64s("q", &self.q).end();
///     }
/// }
///
/// let mut buf = Vec::new();
/// Tick { t: 0.5, q: [1.0, -2.0, 3.25] }.write_json(&mut buf);
/// assert_eq!(buf, br#"{"t":0.5,"q":[1.0,-2.0,3.25]}"#);
/// ```
pub trait LogRecord: Copy + Send + 'static {
    /// MCAP topic of the channel, e.g. `"/controller/tick"`. Unique within one log.
    const TOPIC: &'static str;
    /// Name of the JSON schema, e.g. `"cassie.ControllerTick"` (shown by Foxglove).
    const SCHEMA_NAME: &'static str;
    /// The JSON Schema (draft 2020-12 or earlier) describing [`LogRecord::write_json`]'s output.
    fn json_schema() -> &'static str;
    /// Appends this record as one JSON object to `out` (which the writer thread clears and
    /// reuses; called only on the writer thread, never in the tick).
    fn write_json(&self, out: &mut Vec<u8>);
}
