//! The binary's MCAP channels, next to the controller's `/controller/tick`: one record per
//! robot-out packet (`/robot/tick`), one per safety transition (`/robot/safety`), the latency
//! summary once a second and the whole histogram at exit (`/robot/timing`).

use crate::timing::{BIN_NS, BINS, Histogram, Summary};
use mcap_log::{JsonObject, LogRecord};

/// One robot-out packet and what was sent for it.
#[derive(Clone, Copy, Debug)]
pub struct RobotTick {
    /// Packet time (s, from sequence numbers).
    pub t: f64,
    /// Packet in → torque out (µs).
    pub latency_us: f64,
    /// `safety::Mode` as an integer (0 running, 1 fallback, 2 damping).
    pub mode: u8,
    /// Damping reason (`safety::DampReason` name, or "").
    pub reason: &'static str,
    /// Sequence status name.
    pub seq: &'static str,
    /// Estimator status name.
    pub estimator: &'static str,
    /// The packet was good (valid, in order, estimator healthy).
    pub good: bool,
    /// Torques sent (N·m, motor order).
    pub torque: [f64; 10],
    /// Motor velocities measured (rad/s, motor order).
    pub motor_velocity: [f64; 10],
    /// Estimated contacts [left, right] (the filter's).
    pub contacts: [bool; 2],
    /// Sensed touchdowns [left, right] (the estimator's touchdown detector: the gait clock's).
    pub touchdown: [bool; 2],
    /// Estimated pelvis position (m, world).
    pub pelvis: [f64; 3],
    /// Command (vx, vy, yaw rate).
    pub command: [f64; 3],
}

impl RobotTick {
    /// A zero record.
    pub const EMPTY: RobotTick = RobotTick {
        t: 0.0,
        latency_us: 0.0,
        mode: 2,
        reason: "",
        seq: "",
        estimator: "",
        good: false,
        torque: [0.0; 10],
        motor_velocity: [0.0; 10],
        contacts: [false; 2],
        touchdown: [false; 2],
        pelvis: [0.0; 3],
        command: [0.0; 3],
    };
}

impl LogRecord for RobotTick {
    const TOPIC: &'static str = "/robot/tick";
    const SCHEMA_NAME: &'static str = "cassie.RobotTick";
    fn json_schema() -> &'static str {
        r#"{"type":"object","properties":{"t":{"type":"number"},"latency_us":{"type":"number"},"mode":{"type":"integer"},
"reason":{"type":"string"},"seq":{"type":"string"},"estimator":{"type":"string"},"good":{"type":"boolean"},
"torque":{"type":"array","items":{"type":"number"}},"motor_velocity":{"type":"array","items":{"type":"number"}},
"contacts":{"type":"array","items":{"type":"number"}},"touchdown":{"type":"array","items":{"type":"number"}},"pelvis":{"type":"array","items":{"type":"number"}},
"command":{"type":"array","items":{"type":"number"}}}}"#
    }
    fn write_json(&self, out: &mut Vec<u8>) {
        JsonObject::new(out)
            .f64("t", self.t)
            .f64("latency_us", self.latency_us)
            .u64("mode", u64::from(self.mode))
            .str("reason", self.reason)
            .str("seq", self.seq)
            .str("estimator", self.estimator)
            .bool("good", self.good)
            .f64s("torque", &self.torque)
            .f64s("motor_velocity", &self.motor_velocity)
            .f64s("contacts", &[f64::from(u8::from(self.contacts[0])), f64::from(u8::from(self.contacts[1]))])
            .f64s("touchdown", &[f64::from(u8::from(self.touchdown[0])), f64::from(u8::from(self.touchdown[1]))])
            .f64s("pelvis", &self.pelvis)
            .f64s("command", &self.command)
            .end();
    }
}

/// A safety transition (mode or reason changed), or a notable event.
#[derive(Clone, Copy, Debug)]
pub struct SafetyEvent {
    /// Packet time (s).
    pub t: f64,
    /// Event name, e.g. "damping", "armed", "watchdog", "shutdown_zero".
    pub event: &'static str,
    /// Damping reason or "".
    pub reason: &'static str,
}

impl LogRecord for SafetyEvent {
    const TOPIC: &'static str = "/robot/safety";
    const SCHEMA_NAME: &'static str = "cassie.SafetyEvent";
    fn json_schema() -> &'static str {
        r#"{"type":"object","properties":{"t":{"type":"number"},"event":{"type":"string"},"reason":{"type":"string"}}}"#
    }
    fn write_json(&self, out: &mut Vec<u8>) {
        JsonObject::new(out).f64("t", self.t).str("event", self.event).str("reason", self.reason).end();
    }
}

/// Latency summary (every second) or the whole histogram (`counts` non-empty, at exit).
#[derive(Clone, Copy, Debug)]
pub struct Timing {
    /// Summary so far.
    pub summary: Summary,
    /// Whether `counts` is meaningful (final record).
    pub final_record: bool,
    /// Counts per 2 µs bin (final record only).
    pub counts: [u32; BINS],
}

impl Timing {
    /// From a histogram.
    pub fn from_histogram(h: &Histogram, final_record: bool) -> Self {
        Self { summary: h.summary(), final_record, counts: if final_record { h.counts } else { [0; BINS] } }
    }
}

impl LogRecord for Timing {
    const TOPIC: &'static str = "/robot/timing";
    const SCHEMA_NAME: &'static str = "cassie.TickTiming";
    fn json_schema() -> &'static str {
        r#"{"type":"object","properties":{"n":{"type":"integer"},"median_us":{"type":"number"},"p99_us":{"type":"number"},
"p999_us":{"type":"number"},"max_us":{"type":"number"},"deadline_misses":{"type":"integer"},"deadline_us":{"type":"number"},
"final":{"type":"boolean"},"bin_us":{"type":"number"},"counts":{"type":"array","items":{"type":"number"}}}}"#
    }
    fn write_json(&self, out: &mut Vec<u8>) {
        let s = &self.summary;
        let counts: Vec<f64> = if self.final_record { self.counts.iter().map(|&c| f64::from(c)).collect() } else { Vec::new() };
        JsonObject::new(out)
            .u64("n", s.n)
            .f64("median_us", s.median_us)
            .f64("p99_us", s.p99_us)
            .f64("p999_us", s.p999_us)
            .f64("max_us", s.max_us)
            .u64("deadline_misses", s.deadline_misses)
            .f64("deadline_us", s.deadline_us)
            .bool("final", self.final_record)
            .f64("bin_us", BIN_NS as f64 / 1000.0)
            .f64s("counts", &counts)
            .end();
    }
}

/// Safety events kept in memory by [`EventRing`].
pub const EVENT_RING: usize = 64;

/// The last [`EVENT_RING`] safety events in memory, next to the log (tests read them; the exit
/// summary reports the total). Fixed capacity, no heap.
#[derive(Clone, Copy, Debug)]
pub struct EventRing {
    buf: [SafetyEvent; EVENT_RING],
    /// Events pushed since construction.
    pub total: u64,
}

impl Default for EventRing {
    fn default() -> Self {
        Self { buf: [SafetyEvent { t: 0.0, event: "", reason: "" }; EVENT_RING], total: 0 }
    }
}

impl EventRing {
    /// Appends one event (overwriting the oldest when full).
    pub fn push(&mut self, e: SafetyEvent) {
        self.buf[(self.total % EVENT_RING as u64) as usize] = e;
        self.total += 1;
    }

    /// The events pushed after the first `since` (oldest first; at most the last [`EVENT_RING`]).
    pub fn since(&self, since: u64) -> impl Iterator<Item = SafetyEvent> + '_ {
        let from = since.max(self.total.saturating_sub(EVENT_RING as u64));
        (from..self.total).map(|k| self.buf[(k % EVENT_RING as u64) as usize])
    }
}
