//! The tick's side of logging allocates nothing: 10,000 `log` calls, counted per thread.
#![allow(clippy::unwrap_used, clippy::expect_used)]
mod common;

use common::{SettingsRecord, TickRecord, temp_path};
use mcap_log::{LoggerSettings, MultiLogger};

#[global_allocator]
static GLOBAL: alloc_counter::CountingAllocator = alloc_counter::CountingAllocator;

#[test]
fn log_never_allocates() {
    let path = temp_path("alloc");
    let settings = LoggerSettings { capacity: 16_384, ..Default::default() };
    let mut builder = MultiLogger::builder(&path, settings).expect("create");
    let ticks = builder.channel::<TickRecord>().expect("tick channel");
    let gains = builder.channel_with_capacity::<SettingsRecord>(4).expect("settings channel");
    let logger = builder.start().expect("start");
    let record = TickRecord::sample(1);
    let setting = SettingsRecord { kp: [65.0; 3], kd: [5.0; 3], version: 1 };

    // No warm-up: the very first call must not allocate either.
    alloc_counter::reset();
    alloc_counter::arm();
    for k in 0..10_000_u64 {
        ticks.log(k * 1_000_000, &record);
        if k % 5_000 == 0 {
            gains.log(k * 1_000_000, &setting);
        }
    }
    // The full-queue path (a 4-slot queue overrun) must not allocate either.
    for _ in 0..16 {
        gains.log(0, &setting);
    }
    alloc_counter::disarm();
    let (count, bytes) = (alloc_counter::count(), alloc_counter::bytes());

    assert_eq!(ticks.dropped(), 0);
    let stats = logger.finish().expect("finish");
    assert_eq!(count, 0, "log() allocated {count} times ({bytes} bytes)");
    assert_eq!(stats.channels[0].written, 10_000);
    std::fs::remove_file(&path).ok();
}
