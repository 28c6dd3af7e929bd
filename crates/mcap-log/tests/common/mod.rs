//! Shared fixture: a ~100-float per-tick record, a rare settings record, and a lenient reader.
#![allow(dead_code)] // each test binary uses part of the fixture

use mcap_log::{JsonObject, LogRecord};

/// A per-tick record of 98 f64 plus two integers (≈ the controller's tick log).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TickRecord {
    pub tick: u64,
    pub mode: u8,
    pub t: f64,
    pub alpha: f64,
    pub q: [f64; 32],
    pub v: [f64; 32],
    pub u: [f64; 20],
    pub feet: [[f64; 3]; 4],
}

impl TickRecord {
    pub fn sample(tick: u64) -> Self {
        let x = tick as f64;
        Self {
            tick,
            mode: (tick % 4) as u8,
            t: x * 1e-3,
            alpha: (x * 0.01).sin(),
            q: std::array::from_fn(|i| x + i as f64 * 0.125),
            v: std::array::from_fn(|i| -(i as f64) / 3.0),
            u: std::array::from_fn(|i| (i as f64 + x).cos()),
            feet: std::array::from_fn(|f| [f as f64, 0.5, -0.9]),
        }
    }
}

impl LogRecord for TickRecord {
    const TOPIC: &'static str = "/controller/tick";
    const SCHEMA_NAME: &'static str = "cassie.ControllerTick";
    fn json_schema() -> &'static str {
        r#"{"type":"object","properties":{
            "tick":{"type":"integer"},"mode":{"type":"integer"},
            "t":{"type":"number"},"alpha":{"type":"number"},
            "q":{"type":"array","items":{"type":"number"}},
            "v":{"type":"array","items":{"type":"number"}},
            "u":{"type":"array","items":{"type":"number"}},
            "feet":{"type":"array","items":{"type":"array","items":{"type":"number"}}}}}"#
    }
    fn write_json(&self, out: &mut Vec<u8>) {
        JsonObject::new(out)
            .u64("tick", self.tick)
            .u64("mode", self.mode.into())
            .f64("t", self.t)
            .f64("alpha", self.alpha)
            .f64s("q", &self.q)
            .f64s("v", &self.v)
            .f64s("u", &self.u)
            .f64_rows("feet", &self.feet)
            .end();
    }
}

/// A rarely sent record (gains in force).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SettingsRecord {
    pub kp: [f64; 3],
    pub kd: [f64; 3],
    pub version: u32,
}

impl LogRecord for SettingsRecord {
    const TOPIC: &'static str = "/controller/settings";
    const SCHEMA_NAME: &'static str = "cassie.ControllerSettings";
    fn json_schema() -> &'static str {
        r#"{"type":"object","properties":{"kp":{"type":"array","items":{"type":"number"}},
            "kd":{"type":"array","items":{"type":"number"}},"version":{"type":"integer"}}}"#
    }
    fn write_json(&self, out: &mut Vec<u8>) {
        JsonObject::new(out).f64s("kp", &self.kp).f64s("kd", &self.kd).u64("version", self.version.into()).end();
    }
}

/// One message read back.
#[derive(Debug)]
pub struct Read {
    pub topic: String,
    pub sequence: u32,
    pub log_time: u64,
    pub json: serde_json::Value,
}

/// Reads messages linearly up to the end of the file or the first damaged record (a file cut by
/// a killed process); returns them and whether the file ended cleanly. Panics on invalid JSON.
pub fn read_lenient(path: &std::path::Path) -> (Vec<Read>, bool) {
    let bytes = std::fs::read(path).expect("log file readable");
    let stream =
        mcap::MessageStream::new_with_options(&bytes, mcap::read::Options::IgnoreEndMagic.into()).expect("valid MCAP magic and header");
    let mut out = Vec::new();
    for m in stream {
        match m {
            Ok(m) => out.push(Read {
                topic: m.channel.topic.clone(),
                sequence: m.sequence,
                log_time: m.log_time,
                json: serde_json::from_slice(&m.data).expect("message is valid JSON"),
            }),
            Err(_) => return (out, false),
        }
    }
    (out, true)
}

/// A unique temporary path for one test.
pub fn temp_path(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("mcap-log-{name}-{}.mcap", std::process::id()))
}
