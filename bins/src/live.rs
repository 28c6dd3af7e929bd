//! The binary's MCAP log and `--live` view: the channels of [`crate::robot::Logs`], the
//! controller's tick through [`viz::TickEncoder`] (Foxglove's 3D channels: link transforms,
//! swing splines and footsteps, contact forces, the URDF), to the `--log` file and/or, with
//! `--live [PORT]`, to Foxglove's WebSocket protocol on 127.0.0.1.
//!
//! Threads: the control thread only copies records into preallocated queues (as before); the
//! logger's writer thread encodes them and hands rate-limited copies to the live server, which
//! runs on a thread of its own (`foxglove-live`). Both drop the SCHED_FIFO policy they inherit
//! from `chrt`, so that neither can delay the loop on a shared core.

use std::path::Path;

use mcap_log::{LoggerSettings, MultiLogger};
use thread_priority::ThreadPriority;
use thread_priority::unix::{NormalThreadSchedulePolicy, ThreadSchedulePolicy, set_thread_priority_and_policy, thread_native_id};

use crate::robot::Logs;

/// Drops the calling thread to SCHED_OTHER at the lowest priority (best effort).
pub fn demote_thread() {
    let _ = set_thread_priority_and_policy(
        thread_native_id(),
        ThreadPriority::Min,
        ThreadSchedulePolicy::Normal(NormalThreadSchedulePolicy::Other),
    );
}

/// Opens the log channels: to `path` (if any) and live on 127.0.0.1:`live` (if given; 0 = any
/// free port). None when neither is asked for. Prints the live URL to stderr.
///
/// # Errors
/// A message naming what failed (the file, the port).
pub fn open_logs(path: Option<&Path>, live: Option<u16>) -> Result<Option<Logs>, String> {
    if path.is_none() && live.is_none() {
        return Ok(None);
    }
    if let Some(dir) = path.and_then(Path::parent).filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let tap: Option<Box<dyn mcap_log::Tap>> = match live {
        Some(port) => {
            let settings = viz::LiveSettings { port, ..viz::LiveSettings::default() };
            let tap = viz::LiveTap::start(settings, Some(demote_thread)).map_err(|e| format!("--live: {e}"))?;
            eprintln!("cassie-control: live on ws://127.0.0.1:{} (Foxglove WebSocket; layout docs/foxglove-layout.json)", tap.port());
            Some(Box::new(tap))
        }
        None => None,
    };
    let settings = LoggerSettings { capacity: 8192, ..LoggerSettings::default() };
    let name = |e: mcap_log::LogError| match path {
        Some(p) => format!("{}: {e}", p.display()),
        None => format!("--live: {e}"),
    };
    let mut b = MultiLogger::builder_with(path, settings, tap).map_err(name)?;
    b.on_writer_start(demote_thread);
    let encoder = viz::TickEncoder::new().map_err(|e| format!("model: {e}"))?;
    let tick = b.channel_with_encoder(settings.capacity, encoder).map_err(name)?;
    let robot = b.channel().map_err(name)?;
    let safety = b.channel_with_capacity(1024).map_err(name)?;
    let timing = b.channel_with_capacity(8).map_err(name)?;
    let logger = b.start().map_err(name)?;
    Ok(Some(Logs { tick, robot, safety, timing, logger }))
}
