//! The operator command message and its service: validation, then one suite over the mock and
//! iceoryx2 (publish → receive in order, invalid rejected and counted, queue depth), and the
//! shared-memory specifics (a wrong-size payload type cannot open the service, history 0,
//! owner-only segments, what happens when the publisher exits).
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic
// The wrong-layout payload below derives ZeroCopySend (an `unsafe impl` of a marker trait).
#![allow(unsafe_code)]

use cassie_io::command::{KNOWN_REQUESTS, REQUEST_DAMP, REQUEST_REARM};
use cassie_io::transport::command::{COMMAND_QUEUE, mock_pair};
use cassie_io::*;
use iceoryx2::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

fn unique(tag: &str) -> ShmSettings {
    static N: AtomicUsize = AtomicUsize::new(0);
    ShmSettings::with_prefix(format!("cassie_io_test/{}/{tag}/{}", std::process::id(), N.fetch_add(1, Ordering::Relaxed)))
}

fn lim() -> CommandLimits {
    CommandLimits::default()
}

#[test]
fn validation_accepts_the_bounds_and_names_the_field() {
    let l = lim();
    for c in [
        CommandMsg::velocity(1, 0.0, 0.0, 0.0),
        CommandMsg::velocity(2, 2.0, 0.5, -1.0),
        CommandMsg::velocity(3, -1.0, -0.5, 1.0).with_rearm(),
        CommandMsg::velocity(4, 1.0, 0.0, 0.0).with_damp(),
    ] {
        assert_eq!(validate_command(&c, &l), Ok(()), "{c:?}");
    }
    let err = |vx, vy, w| validate_command(&CommandMsg::velocity(9, vx, vy, w), &l).unwrap_err();
    assert_eq!(err(f64::NAN, 0.0, 0.0).field_name(), "vx");
    assert_eq!(err(0.0, f64::INFINITY, 0.0).field_name(), "vy");
    assert_eq!(err(0.0, 0.0, f64::NEG_INFINITY).field_name(), "yaw_rate");
    assert_eq!(err(2.01, 0.0, 0.0), CommandError::OutOfRange { field: CommandField::Vx, value: 2.01, min: -1.0, max: 2.0 });
    assert_eq!(err(-1.5, 0.0, 0.0).field_name(), "vx");
    assert_eq!(err(0.0, -0.6, 0.0), CommandError::OutOfRange { field: CommandField::Vy, value: -0.6, min: -0.5, max: 0.5 });
    assert_eq!(err(0.0, 0.0, 1.2).field_name(), "yaw_rate");
    assert!(err(f64::NAN, 0.0, 0.0).to_string().contains("vx"));
    let mut c = CommandMsg::velocity(1, 0.0, 0.0, 0.0);
    c.requests = 1 << 7;
    assert_eq!(validate_command(&c, &l), Err(CommandError::UnknownRequest { bits: 1 << 7 }));
    c.requests = REQUEST_REARM | REQUEST_DAMP;
    assert_eq!(validate_command(&c, &l), Err(CommandError::ConflictingRequests));
    assert_eq!(KNOWN_REQUESTS, 3);
    // Configurable bounds.
    let tight = CommandLimits { vx: [0.0, 0.5], vy_max: 0.0, yaw_rate_max: 0.1 };
    assert!(validate_command(&CommandMsg::velocity(1, 0.5, 0.0, 0.1), &tight).is_ok());
    assert!(validate_command(&CommandMsg::velocity(1, 0.6, 0.0, 0.0), &tight).is_err());
    assert!(validate_command(&CommandMsg::velocity(1, 0.0, 0.01, 0.0), &tight).is_err());
}

#[test]
fn limits_themselves_are_checked() {
    assert_eq!(lim().validate(), Ok(()));
    let bad = [
        CommandLimits { vx: [1.0, 2.0], ..lim() }, // does not contain 0: "stop" would be invalid
        CommandLimits { vx: [0.0, f64::NAN], ..lim() },
        CommandLimits { vy_max: -0.1, ..lim() },
        CommandLimits { yaw_rate_max: f64::INFINITY, ..lim() },
    ];
    let fields = [CommandField::Vx, CommandField::Vx, CommandField::Vy, CommandField::YawRate];
    for (l, f) in bad.iter().zip(fields) {
        assert!(matches!(l.validate(), Err(CommandLimitsError::Invalid { field, .. }) if field == f), "{l:?}");
    }
}

fn recv_within<R: CommandReceiver>(r: &mut R, t: Duration) -> Result<Option<CommandMsg>, TransportError> {
    let t0 = Instant::now();
    loop {
        match r.recv_command() {
            Ok(None) if t0.elapsed() < t => std::thread::yield_now(),
            other => return other,
        }
    }
}

/// The same checks over any sender/receiver pair.
fn suite<S: CommandSender, R: CommandReceiver>(mk: impl Fn() -> (S, R)) {
    let t = Duration::from_secs(2);
    // Nothing sent: nothing received, without blocking.
    let (_s, mut r) = mk();
    assert_eq!(r.recv_command(), Ok(None));

    // In order, unchanged, each once.
    let (mut s, mut r) = mk();
    let sent = [
        CommandMsg::velocity(10, 1.0, 0.1, -0.2),
        CommandMsg::velocity(11, 1.0, 0.1, -0.2).with_rearm(),
        CommandMsg::velocity(12, 0.5, 0.0, 0.0),
    ];
    for c in &sent {
        assert_eq!(s.send_command(c), Ok(1), "delivered to the one receiver");
    }
    for c in &sent {
        assert_eq!(recv_within(&mut r, t), Ok(Some(*c)));
    }
    assert_eq!(r.recv_command(), Ok(None));
    assert_eq!(r.command_stats(), CommandStats { received: 3, invalid: 0 });

    // Invalid: rejected with the field, counted, and the next message still comes through.
    let (mut s, mut r) = mk();
    s.send_command(&CommandMsg::velocity(20, f64::NAN, 0.0, 0.0)).unwrap();
    s.send_command(&CommandMsg::velocity(21, 9.0, 0.0, 0.0)).unwrap();
    s.send_command(&CommandMsg::velocity(22, 1.0, 0.0, 0.0)).unwrap();
    match recv_within(&mut r, t) {
        Err(TransportError::InvalidCommand { error, seq: 20 }) => assert_eq!(error.field_name(), "vx"),
        other => panic!("expected the NaN command rejected, got {other:?}"),
    }
    assert!(matches!(r.recv_command(), Err(TransportError::InvalidCommand { error: CommandError::OutOfRange { .. }, seq: 21 })));
    assert_eq!(recv_within(&mut r, t).unwrap().unwrap().seq, 22);
    assert_eq!(r.command_stats(), CommandStats { received: 3, invalid: 2 });

    // Beyond the queue depth the oldest are dropped; the newest arrive in order.
    let (mut s, mut r) = mk();
    let n = COMMAND_QUEUE as u64 + 4;
    for k in 0..n {
        s.send_command(&CommandMsg::velocity(100 + k, 0.0, 0.0, 0.0)).unwrap();
    }
    let mut got = Vec::new();
    while let Some(c) = recv_within(&mut r, Duration::from_millis(100)).unwrap() {
        got.push(c.seq);
    }
    let want: Vec<u64> = (100 + n - COMMAND_QUEUE as u64..100 + n).collect();
    assert_eq!(got, want);
}

#[test]
fn suite_mock() {
    suite(|| mock_pair(lim()));
}

#[test]
fn suite_shm() {
    suite(|| {
        let s = unique("suite");
        let r = CommandSubscriber::new(&s, lim()).unwrap();
        let p = CommandPublisher::new(&s).unwrap();
        (p, r)
    });
}

#[test]
fn subscriber_limits_are_its_own() {
    let s = unique("limits");
    let mut r = CommandSubscriber::new(&s, CommandLimits { vx: [-0.5, 0.5], ..lim() }).unwrap();
    let mut p = CommandPublisher::new(&s).unwrap();
    p.send_command(&CommandMsg::velocity(1, 1.0, 0.0, 0.0)).unwrap();
    let e = recv_within(&mut r, Duration::from_secs(2)).unwrap_err();
    assert!(matches!(e, TransportError::InvalidCommand { error: CommandError::OutOfRange { max, .. }, .. } if max == 0.5), "{e:?}");
}

/// A payload with the command's registered type name but another size (an old or foreign
/// sender): iceoryx2 compares size and alignment and refuses to connect it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, ZeroCopySend)]
#[type_name("cassie_io::CommandMsg/1")]
struct ShortCommand {
    seq: u64,
    vx: f64,
}

fn open_short(s: &ShmSettings) -> Result<(), String> {
    let node =
        NodeBuilder::new().signal_handling_mode(SignalHandlingMode::Disabled).create::<ipc::Service>().map_err(|e| format!("{e:?}"))?;
    let name = ServiceName::new(&s.command_name()).map_err(|e| format!("{e:?}"))?;
    let svc = node
        .service_builder(&name)
        .publish_subscribe::<ShortCommand>()
        .history_size(0)
        .subscriber_max_buffer_size(COMMAND_QUEUE)
        .enable_safe_overflow(true)
        .max_publishers(8)
        .max_subscribers(2)
        .open_or_create()
        .map_err(|e| format!("{e:?}"))?;
    let p = svc.publisher_builder().create().map_err(|e| format!("{e:?}"))?;
    p.send_copy(ShortCommand { seq: 1, vx: 1.0 }).map_err(|e| format!("{e:?}"))?;
    Ok(())
}

#[test]
fn a_wrong_size_payload_cannot_reach_the_robot() {
    assert_eq!(core::mem::size_of::<CommandMsg>(), 40);
    assert_ne!(core::mem::size_of::<ShortCommand>(), core::mem::size_of::<CommandMsg>());
    // The robot's subscriber exists: a 16-byte sender cannot open the service.
    let s = unique("wrong_size");
    let mut r = CommandSubscriber::new(&s, lim()).unwrap();
    let e = open_short(&s).unwrap_err();
    assert!(e.contains("Incompatible"), "{e}");
    assert_eq!(r.recv_command(), Ok(None));
    // The foreign sender came first: the robot's subscriber refuses the service (typed error).
    let s = unique("wrong_size_first");
    let node = NodeBuilder::new().signal_handling_mode(SignalHandlingMode::Disabled).create::<ipc::Service>().unwrap();
    let svc = node
        .service_builder(&ServiceName::new(&s.command_name()).unwrap())
        .publish_subscribe::<ShortCommand>()
        .subscriber_max_buffer_size(COMMAND_QUEUE)
        .max_publishers(8)
        .create()
        .unwrap();
    match CommandSubscriber::new(&s, lim()) {
        Err(SetupError::Shm { op: "open_or_create", detail }) => assert!(detail.contains("Incompatible"), "{detail}"),
        Err(e) => panic!("unexpected error {e}"),
        Ok(_) => panic!("a wrong-size service was opened"),
    }
    drop(svc);
}

#[test]
fn no_history_a_late_subscriber_sees_no_old_command() {
    let s = unique("history");
    let mut p = CommandPublisher::new(&s).unwrap();
    assert_eq!(p.send_command(&CommandMsg::velocity(1, 0.0, 0.0, 0.0).with_rearm()), Ok(0), "nobody listening");
    assert_eq!(p.receivers(), 0);
    let mut r = CommandSubscriber::new(&s, lim()).unwrap();
    assert_eq!(p.receivers(), 1);
    std::thread::sleep(Duration::from_millis(20));
    assert_eq!(r.recv_command(), Ok(None), "the old re-arm request is not replayed");
    p.send_command(&CommandMsg::velocity(2, 0.0, 0.0, 0.0)).unwrap();
    assert_eq!(recv_within(&mut r, Duration::from_secs(2)).unwrap().unwrap().seq, 2);
}

/// iceoryx2 0.10 drops a publisher's unread samples with the publisher: a sender that exits
/// right after sending loses the command. Pinned here because the operator CLI relies on it
/// knowing this (it keeps its publisher open for `--linger-ms` after the last send).
#[test]
fn a_command_is_lost_if_its_publisher_exits_before_it_is_read() {
    let s = unique("exit");
    let mut r = CommandSubscriber::new(&s, lim()).unwrap();
    {
        let mut p = CommandPublisher::new(&s).unwrap();
        assert_eq!(p.send_command(&CommandMsg::velocity(5, 1.0, 0.0, 0.0)), Ok(1));
    }
    assert_eq!(recv_within(&mut r, Duration::from_millis(200)), Ok(None));
    let mut p = CommandPublisher::new(&s).unwrap();
    p.send_command(&CommandMsg::velocity(6, 1.0, 0.0, 0.0)).unwrap();
    assert_eq!(recv_within(&mut r, Duration::from_secs(2)).unwrap().unwrap().seq, 6, "while it is open it is delivered");
}

#[test]
fn publisher_sequence_numbers_increase_across_publishers() {
    let s = unique("seq");
    let mut a = CommandPublisher::new(&s).unwrap();
    let mut last = 0;
    for _ in 0..1000 {
        let n = a.next_seq();
        assert!(n > last);
        last = n;
    }
    let mut b = CommandPublisher::new(&s).unwrap();
    assert!(b.next_seq() > last, "a later publisher continues after the earlier one (same clock)");
}

#[cfg(unix)]
#[test]
fn command_segments_are_owner_only() {
    use std::os::unix::fs::{MetadataExt, PermissionsExt};
    let list = || -> Vec<std::path::PathBuf> {
        std::fs::read_dir("/dev/shm")
            .map(|rd| rd.flatten().map(|e| e.path()).filter(|p| p.to_string_lossy().contains("iox2")).collect())
            .unwrap_or_default()
    };
    let before: std::collections::HashSet<_> = list().into_iter().collect();
    let s = unique("perm");
    let _r = CommandSubscriber::new(&s, lim()).unwrap();
    let _p = CommandPublisher::new(&s).unwrap();
    let uid = std::fs::metadata("/proc/self").unwrap().uid();
    let mut checked = 0;
    for p in list().into_iter().filter(|p| !before.contains(p)) {
        let Ok(m) = std::fs::metadata(&p) else { continue }; // a parallel test may have removed it
        if p.to_string_lossy().ends_with(".global_mgmt") || m.uid() != uid {
            continue;
        }
        assert_eq!(m.permissions().mode() & 0o077, 0, "{} is mode {:o}", p.display(), m.permissions().mode());
        checked += 1;
    }
    assert!(checked > 0, "no new iceoryx2 segment found");
}
