//! Crash safety: a child process logging at 1 kHz is killed (SIGKILL, SIGTERM, SIGINT) after
//! ~0.5 s; the file it leaves must read back linearly up to the last flushed chunk.
//!
//! The child is this test binary re-run on `child_logs_at_1khz` with `MCAP_LOG_CRASH_CHILD` set
//! (without it that test returns at once). It prints how many ticks it has logged every 10 ticks.
#![allow(clippy::unwrap_used, clippy::expect_used)]
mod common;

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use common::{SettingsRecord, TickRecord, read_lenient, temp_path};
use mcap_log::{LoggerSettings, MultiLogger};

const CHILD_ENV: &str = "MCAP_LOG_CRASH_CHILD";

#[test]
fn child_logs_at_1khz() {
    let Some(path) = std::env::var_os(CHILD_ENV) else { return };
    let settings = LoggerSettings { flush_every: 100, flush_interval: Duration::from_millis(50), ..Default::default() };
    let mut builder = MultiLogger::builder(&path, settings).expect("create");
    let ticks = builder.channel::<TickRecord>().expect("tick channel");
    let gains = builder.channel_with_capacity::<SettingsRecord>(8).expect("settings channel");
    let _logger = builder.start().expect("start");
    gains.log(0, &SettingsRecord { kp: [65.0; 3], kd: [5.0; 3], version: 7 });
    let start = Instant::now();
    for k in 0_u64.. {
        let due = Duration::from_millis(k);
        if let Some(wait) = due.checked_sub(start.elapsed()) {
            std::thread::sleep(wait);
        }
        ticks.log(k * 1_000_000, &TickRecord::sample(k));
        if k % 10 == 9 {
            println!("{}", k + 1);
        }
    }
}

fn kill_child_and_read(signal: &str) {
    let path = temp_path(&format!("crash-{signal}"));
    let exe = std::env::current_exe().expect("test binary path");
    let mut child = Command::new(exe)
        .args(["child_logs_at_1khz", "--exact", "--nocapture", "--test-threads=1"])
        .env(CHILD_ENV, &path)
        .stdout(Stdio::piped())
        .spawn()
        .expect("spawn child");
    let logged = Arc::new(AtomicU64::new(0));
    let stdout = child.stdout.take().expect("child stdout");
    let reader = {
        let logged = Arc::clone(&logged);
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                if let Ok(n) = line.trim().parse::<u64>() {
                    logged.store(n, Ordering::Relaxed);
                }
            }
        })
    };
    while logged.load(Ordering::Relaxed) == 0 {
        std::thread::sleep(Duration::from_millis(5));
        assert!(child.try_wait().expect("poll child").is_none(), "child exited early");
    }
    std::thread::sleep(Duration::from_millis(500));
    let at_kill = logged.load(Ordering::Relaxed);
    if signal == "KILL" {
        child.kill().expect("SIGKILL");
    } else {
        let status = Command::new("kill").args(["-s", signal, &child.id().to_string()]).status().expect("run kill");
        assert!(status.success());
    }
    let status = child.wait().expect("wait child");
    reader.join().ok();
    assert!(!status.success(), "the child must die from the signal");

    let (messages, clean) = read_lenient(&path);
    let ticks: Vec<_> = messages.iter().filter(|m| m.topic == "/controller/tick").collect();
    eprintln!(
        "SIG{signal}: child had logged ≥ {at_kill} ticks; recovered {} ticks, {} messages in all; file ended cleanly: {clean}; {} bytes",
        ticks.len(),
        messages.len(),
        std::fs::metadata(&path).map_or(0, |m| m.len()),
    );
    assert!(messages.iter().any(|m| m.topic == "/controller/settings" && m.json["version"] == 7));
    // The prefix is contiguous: no drops and no holes, every message is a valid record.
    for (k, m) in ticks.iter().enumerate() {
        assert_eq!(u64::from(m.sequence), k as u64);
        assert_eq!(m.json["tick"], k as u64);
        assert_eq!(m.log_time, k as u64 * 1_000_000);
        assert_eq!(m.json["q"].as_array().map(Vec::len), Some(32));
    }
    // Lost at most one flush (100 messages or 50 ms) plus the queue; "most" with a wide margin
    // for a loaded machine.
    assert!(ticks.len() as u64 >= at_kill / 2, "recovered {} of ≥ {at_kill}", ticks.len());
    if std::env::var_os("MCAP_LOG_KEEP").is_none() {
        std::fs::remove_file(&path).ok();
    }
}

#[test]
fn sigkill_leaves_a_readable_prefix() {
    kill_child_and_read("KILL");
}

#[test]
fn sigterm_leaves_a_readable_prefix() {
    kill_child_and_read("TERM");
}

#[test]
fn sigint_leaves_a_readable_prefix() {
    kill_child_and_read("INT");
}
