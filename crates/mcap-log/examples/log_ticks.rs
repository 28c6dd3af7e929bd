//! Logs two seconds of a 1 kHz loop (a per-tick record and one settings record) to an MCAP file
//! that Foxglove opens as is, then prints the totals.
//!
//! `cargo run -p mcap-log --example log_ticks -- /tmp/ticks.mcap`, then in Python
//! `cassie_control.logs.read("/tmp/ticks.mcap")["/tick"]["q"]` is a (2000, 3) array.
use std::time::{Duration, Instant};

use mcap_log::{JsonObject, LogError, LogRecord, LoggerSettings, MultiLogger};

#[derive(Clone, Copy)]
struct Tick {
    tick: u64,
    q: [f64; 3],
}

impl LogRecord for Tick {
    const TOPIC: &'static str = "/tick";
    const SCHEMA_NAME: &'static str = "example.Tick";
    fn json_schema() -> &'static str {
        r#"{"type":"object","properties":{"tick":{"type":"integer"},"q":{"type":"array","items":{"type":"number"}}}}"#
    }
    fn write_json(&self, out: &mut Vec<u8>) {
        JsonObject::new(out).u64("tick", self.tick).f64s("q", &self.q).end();
    }
}

#[derive(Clone, Copy)]
struct Gains {
    kp: f64,
    kd: f64,
}

impl LogRecord for Gains {
    const TOPIC: &'static str = "/settings";
    const SCHEMA_NAME: &'static str = "example.Gains";
    fn json_schema() -> &'static str {
        r#"{"type":"object","properties":{"kp":{"type":"number"},"kd":{"type":"number"}}}"#
    }
    fn write_json(&self, out: &mut Vec<u8>) {
        JsonObject::new(out).f64("kp", self.kp).f64("kd", self.kd).end();
    }
}

fn main() -> Result<(), LogError> {
    let path = std::env::args().nth(1).unwrap_or_else(|| "ticks.mcap".into());
    let mut builder = MultiLogger::builder(&path, LoggerSettings::default())?;
    let ticks = builder.channel::<Tick>()?;
    let gains = builder.channel_with_capacity::<Gains>(8)?;
    let logger = builder.start()?;
    gains.log(0, &Gains { kp: 65.0, kd: 5.0 });
    let start = Instant::now();
    for k in 0..2000_u64 {
        if let Some(wait) = Duration::from_millis(k).checked_sub(start.elapsed()) {
            std::thread::sleep(wait);
        }
        let t = k as f64 * 1e-3;
        ticks.log(k * 1_000_000, &Tick { tick: k, q: [t.sin(), t.cos(), t] });
    }
    let stats = logger.finish()?;
    println!("{path}: {} messages written, {} dropped", stats.written, stats.dropped);
    Ok(())
}
