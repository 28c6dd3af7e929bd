//! The status service over iceoryx2: newest-only delivery, no history for a late subscriber, and
//! the binary's final status still readable after it exits by a subscriber that was reading.
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

use cassie_io::status::{FLAG_FINAL, MODE_NAMES, REASON_NAMES};
use cassie_io::*;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

fn unique(tag: &str) -> ShmSettings {
    static N: AtomicUsize = AtomicUsize::new(0);
    ShmSettings::with_prefix(format!("cassie_io_test/{}/status_{tag}/{}", std::process::id(), N.fetch_add(1, Ordering::Relaxed)))
}

fn status(seq: u64, mode: u32, reason: u32) -> StatusMsg {
    StatusMsg { seq, t: seq as f64 * 0.02, mode, reason, packets: 40 * seq, ..StatusMsg::default() }
}

fn latest_within(s: &mut StatusSubscriber, t: Duration) -> Option<StatusMsg> {
    let end = Instant::now() + t;
    loop {
        if let Some(m) = s.latest().unwrap() {
            return Some(m);
        }
        if Instant::now() > end {
            return None;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}

#[test]
fn an_attached_subscriber_gets_the_newest_status_only() {
    let s = unique("newest");
    let mut sub = StatusSubscriber::new(&s).unwrap();
    let mut p = StatusPublisher::new(&s).unwrap();
    assert_eq!(p.subscribers(), 1);
    for k in 1..=3 {
        assert_eq!(p.publish(&status(k, 0, 0)), Ok(1));
    }
    let m = latest_within(&mut sub, Duration::from_secs(2)).unwrap();
    assert_eq!((m.seq, m.packets, m.mode_name()), (3, 120, "running"));
    assert_eq!(sub.latest(), Ok(None), "older samples were replaced, not queued");
}

#[test]
fn a_late_subscriber_gets_the_next_status_not_an_old_one() {
    let s = unique("history");
    let mut p = StatusPublisher::new(&s).unwrap();
    assert_eq!(p.publish(&status(7, 2, 4)), Ok(0), "nobody listening yet");
    let mut sub = StatusSubscriber::new(&s).unwrap();
    assert_eq!(latest_within(&mut sub, Duration::from_millis(50)), None);
    p.publish(&status(8, 0, 0)).unwrap();
    let m = latest_within(&mut sub, Duration::from_secs(2)).unwrap();
    assert_eq!((m.seq, m.mode_name(), m.reason_name()), (8, "running", ""));
}

#[test]
fn the_final_status_outlives_the_publisher_for_a_subscriber_that_was_reading() {
    let s = unique("final");
    let mut sub = StatusSubscriber::new(&s).unwrap();
    {
        let mut p = StatusPublisher::new(&s).unwrap();
        p.publish(&status(9, 0, 0)).unwrap();
        assert_eq!(latest_within(&mut sub, Duration::from_secs(2)).unwrap().seq, 9);
        p.publish(&StatusMsg { flags: FLAG_FINAL, ..status(10, 2, 7) }).unwrap();
    }
    let m = latest_within(&mut sub, Duration::from_secs(2)).expect("the final status after the publisher exited");
    assert!(m.seq == 10 && m.has(FLAG_FINAL) && m.reason_name() == "shutdown", "{m:?}");
}

#[test]
fn names_cover_every_code_the_binary_uses() {
    assert_eq!(MODE_NAMES, ["running", "fallback", "damping"]);
    assert_eq!(REASON_NAMES[0], "");
    assert!(REASON_NAMES[1..].iter().all(|n| !n.is_empty() && n.chars().all(|c| c.is_ascii_lowercase() || c == '_')));
}
