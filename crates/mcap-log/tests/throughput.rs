//! Throughput: 30,000 records of 98 f64 each, capacity 4096.
//!
//! Measured here (2 cores, test profile, 2026-12-13): the producer pushes ~3.9 M records/s, the
//! writer serialises and writes ~0.29 M records/s (~3.4 µs a record, 1.3 kB of JSON). A producer
//! pushing as fast as it can therefore overruns a 4096-slot queue after ~4,500 records: the
//! unpaced burst drops most records *by design* (the tick never waits) and checks only that
//! every record is accounted for. Paced at 20 kHz — 20× the control rate — the writer keeps up
//! with a 14× margin and nothing is dropped.
#![allow(clippy::unwrap_used, clippy::expect_used)]
mod common;

use std::time::{Duration, Instant};

use common::{TickRecord, read_lenient, temp_path};
use mcap_log::{Logger, LoggerSettings};

const N: u64 = 30_000;

fn settings() -> LoggerSettings {
    LoggerSettings { capacity: 4096, ..Default::default() }
}

#[test]
fn paced_20khz_30k_records_drops_nothing() {
    let path = temp_path("throughput-paced");
    let logger = Logger::<TickRecord>::create(&path, settings()).expect("create");
    let start = Instant::now();
    for k in 0..N {
        logger.log(k * 50_000, &TickRecord::sample(k));
        if k % 20 == 19 {
            // 20 records a millisecond, against the deadline (so a late wake-up catches up).
            let due = Duration::from_micros((k + 1) * 50);
            if let Some(wait) = due.checked_sub(start.elapsed()) {
                std::thread::sleep(wait);
            }
        }
    }
    let stats = logger.finish().expect("finish");
    eprintln!("paced: {N} records in {:.2} s, dropped {}", start.elapsed().as_secs_f64(), stats.dropped);
    assert_eq!(stats.dropped, 0, "the writer fell behind a 20 kHz producer");
    assert_eq!(stats.written, N);
    let (messages, clean) = read_lenient(&path);
    assert!(clean);
    assert_eq!(messages.len() as u64, N);
    assert!(messages.iter().enumerate().all(|(i, m)| m.json["tick"] == i as u64));
    std::fs::remove_file(&path).ok();
}

#[test]
fn full_speed_burst_accounts_for_every_record() {
    let path = temp_path("throughput-burst");
    let logger = Logger::<TickRecord>::create(&path, settings()).expect("create");
    let start = Instant::now();
    for k in 0..N {
        logger.log(k * 1_000_000, &TickRecord::sample(k));
    }
    let pushed = start.elapsed();
    let stats = logger.finish().expect("finish");
    let total = start.elapsed();
    eprintln!(
        "burst: pushed {N} in {:.1} ms ({:.2} M records/s); writer wrote {} by {:.1} ms ({:.2} M records/s); dropped {}",
        pushed.as_secs_f64() * 1e3,
        N as f64 / pushed.as_secs_f64() / 1e6,
        stats.written,
        total.as_secs_f64() * 1e3,
        stats.written as f64 / total.as_secs_f64() / 1e6,
        stats.dropped,
    );
    assert_eq!(stats.written + stats.dropped, N);
    let (messages, clean) = read_lenient(&path);
    assert!(clean);
    assert_eq!(messages.len() as u64, stats.written);
    // Dropped records are the gaps in the producer-side sequence numbers.
    let mut expected = 0_u64;
    let mut gaps = 0_u64;
    for m in &messages {
        let seq = u64::from(m.sequence);
        assert!(seq >= expected, "sequence numbers increase");
        gaps += seq - expected;
        expected = seq + 1;
    }
    gaps += N - expected;
    assert_eq!(gaps, stats.dropped);
    for m in &messages {
        assert_eq!(m.json["tick"], u64::from(m.sequence));
    }
    std::fs::remove_file(&path).ok();
}
