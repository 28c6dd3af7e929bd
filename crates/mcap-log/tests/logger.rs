//! Logger lifecycle: round trip of two channels, drop counting, typed errors, file summary.
#![allow(clippy::unwrap_used, clippy::expect_used)]
mod common;

use common::{SettingsRecord, TickRecord, read_lenient, temp_path};
use mcap_log::{LogError, Logger, LoggerSettings, MultiLogger};

#[test]
fn two_channels_round_trip_and_summary() {
    let path = temp_path("roundtrip");
    let mut builder = MultiLogger::builder(&path, LoggerSettings::default()).expect("create");
    let ticks = builder.channel::<TickRecord>().expect("ticks");
    let gains = builder.channel_with_capacity::<SettingsRecord>(4).expect("settings");
    let logger = builder.start().expect("start");
    let setting = SettingsRecord { kp: [65.0, 1.5, -2.0], kd: [5.0; 3], version: 2 };
    assert!(gains.log(0, &setting));
    for k in 0..1000 {
        assert!(ticks.log(k * 1_000_000, &TickRecord::sample(k)));
    }
    let stats = logger.finish().expect("finish");
    assert_eq!((stats.written, stats.dropped), (1001, 0));
    assert_eq!(stats.channels[0].topic, "/controller/tick");
    assert_eq!((stats.channels[0].written, stats.channels[1].written), (1000, 1));

    let (messages, clean) = read_lenient(&path);
    assert!(clean);
    let s = messages.iter().find(|m| m.topic == "/controller/settings").expect("settings message");
    assert_eq!(s.json["kp"], serde_json::json!([65.0, 1.5, -2.0]));
    let ticks: Vec<_> = messages.iter().filter(|m| m.topic == "/controller/tick").collect();
    for (k, m) in ticks.iter().enumerate() {
        let r = TickRecord::sample(k as u64);
        assert_eq!(m.log_time, k as u64 * 1_000_000);
        assert_eq!(m.json["mode"], u64::from(r.mode));
        assert_eq!(m.json["alpha"].as_f64(), Some(r.alpha)); // shortest round-trip floats
        let q: Vec<f64> = serde_json::from_value(m.json["q"].clone()).expect("q");
        assert_eq!(q, r.q);
        let feet: Vec<[f64; 3]> = serde_json::from_value(m.json["feet"].clone()).expect("feet");
        assert_eq!(feet, r.feet);
    }

    // finish() wrote an indexed summary with the JSON schemas.
    let bytes = std::fs::read(&path).expect("read");
    let summary = mcap::Summary::read(&bytes).expect("summary").expect("has summary");
    let stats = summary.stats.expect("statistics");
    assert_eq!((stats.message_count, stats.channel_count, stats.schema_count), (1001, 2, 2));
    assert!(!summary.chunk_indexes.is_empty());
    for channel in summary.channels.values() {
        assert_eq!(channel.message_encoding, "json");
        let schema = channel.schema.as_ref().expect("schema");
        assert_eq!(schema.encoding, "jsonschema");
        serde_json::from_slice::<serde_json::Value>(&schema.data).expect("schema is JSON");
    }
    std::fs::remove_file(&path).ok();
}

#[test]
fn full_queue_and_finished_writer_count_drops() {
    let path = temp_path("drops");
    let settings = LoggerSettings { capacity: 8, ..Default::default() };
    let mut builder = MultiLogger::builder(&path, settings).expect("create");
    let ticks = builder.channel::<TickRecord>().expect("ticks");
    let logger = builder.start().expect("start");
    let n = 5_000;
    let accepted = (0..n).filter(|&k| ticks.log(k, &TickRecord::sample(k))).count() as u64;
    let stats = logger.finish().expect("finish");
    assert_eq!(stats.written, accepted);
    assert_eq!(stats.written + stats.dropped, n);
    assert_eq!(ticks.dropped(), stats.dropped);
    // The writer has gone: every further record is dropped, counted, and `log` says so.
    assert!(!ticks.log(0, &TickRecord::sample(0)));
    assert_eq!(ticks.dropped(), stats.dropped + 1);
    assert_eq!(read_lenient(&path).0.len() as u64, stats.written);
    std::fs::remove_file(&path).ok();
}

#[test]
fn drop_without_finish_still_writes_the_footer() {
    let path = temp_path("dropfinish");
    {
        let logger = Logger::<TickRecord>::create(&path, LoggerSettings::default()).expect("create");
        for k in 0..10 {
            logger.log(k, &TickRecord::sample(k));
        }
        assert_eq!(logger.dropped(), 0);
    }
    let bytes = std::fs::read(&path).expect("read");
    let summary = mcap::Summary::read(&bytes).expect("summary").expect("has summary");
    assert_eq!(summary.stats.map(|s| s.message_count), Some(10));
    std::fs::remove_file(&path).ok();
}

#[test]
fn typed_errors() {
    let path = temp_path("errors");
    let bad = LoggerSettings { capacity: 0, ..Default::default() };
    assert!(matches!(MultiLogger::builder(&path, bad), Err(LogError::InvalidSetting("capacity"))));
    let bad = LoggerSettings { flush_every: 0, ..Default::default() };
    assert!(matches!(bad.validate(), Err(LogError::InvalidSetting("flush_every"))));
    let mut builder = MultiLogger::builder(&path, LoggerSettings::default()).expect("create");
    let _ticks = builder.channel::<TickRecord>().expect("ticks");
    assert!(matches!(builder.channel::<TickRecord>(), Err(LogError::DuplicateTopic(t)) if t == "/controller/tick"));
    assert!(matches!(builder.channel_with_capacity::<SettingsRecord>(0), Err(LogError::InvalidSetting("capacity"))));
    drop(builder);
    let missing = std::env::temp_dir().join("mcap-log-no-such-dir/x.mcap");
    assert!(matches!(MultiLogger::builder(&missing, LoggerSettings::default()), Err(LogError::Create { .. })));
    std::fs::remove_file(&path).ok();
}
