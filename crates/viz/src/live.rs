//! [`LiveTap`]: the log's channels served live over Foxglove's WebSocket protocol.
//!
//! The server runs on a thread of its own (`foxglove-live`, a single-threaded tokio runtime),
//! bound to 127.0.0.1 only. The logger's writer thread hands it messages through a bounded queue
//! ([`LiveSettings::queue`]; a full queue drops the message and counts it): neither the control
//! thread nor the writer ever waits for the network. Each channel is rate-limited to
//! [`LiveSettings::rate_hz`] messages per second of log time (the file keeps every tick);
//! latched channels (the robot description) are re-sent every [`LiveSettings::latched_period`]
//! so that a viewer connecting late still gets them.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use foxglove::{ChannelBuilder, Context, PartialMetadata, RawChannel, Schema, WebSocketServer};
use mcap_log::{ChannelSpec, LogError, Tap};
use tokio::sync::mpsc;

use crate::VizError;

/// Settings of the live server. Every field has a default.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LiveSettings {
    /// TCP port on 127.0.0.1 (0: any free port; [`LiveTap::port`] says which). Default 8765,
    /// Foxglove's usual port.
    pub port: u16,
    /// Messages per second and channel sent live (of log time). Default 50.
    pub rate_hz: f64,
    /// Capacity of the writer → server queue (messages). Default 1024.
    pub queue: usize,
    /// Latched channels are re-sent this often (wall time). Default 1 s.
    pub latched_period: Duration,
}

impl Default for LiveSettings {
    fn default() -> Self {
        Self { port: 8765, rate_hz: 50.0, queue: 1024, latched_period: Duration::from_secs(1) }
    }
}

impl LiveSettings {
    /// Checks ranges: `rate_hz` finite and > 0, `queue` > 0.
    ///
    /// # Errors
    /// [`VizError::InvalidSetting`] naming the first bad field.
    pub fn validate(&self) -> Result<(), VizError> {
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0) {
            return Err(VizError::InvalidSetting("rate_hz"));
        }
        if self.queue == 0 {
            return Err(VizError::InvalidSetting("queue"));
        }
        Ok(())
    }
}

/// Counters of a live server, shared with whoever started it.
#[derive(Debug, Default)]
pub struct LiveStats {
    /// Messages handed to the server.
    pub sent: AtomicU64,
    /// Messages dropped because the queue was full.
    pub dropped: AtomicU64,
    /// Messages skipped by the rate limit.
    pub skipped: AtomicU64,
}

enum Command {
    Add(ChannelSpec, std::sync::mpsc::Sender<Result<usize, String>>),
    Message { channel: usize, log_time: u64, data: Vec<u8> },
}

struct ChannelState {
    latched: bool,
    last_sent: Option<u64>,
    last: Option<(u64, Vec<u8>)>,
}

/// A [`Tap`] that serves every channel of a log live (see the module docs).
pub struct LiveTap {
    tx: Option<mpsc::Sender<Command>>,
    thread: Option<JoinHandle<()>>,
    port: u16,
    min_interval_ns: u64,
    latched_period: Duration,
    last_latched: Instant,
    channels: Vec<ChannelState>,
    stats: Arc<LiveStats>,
}

impl LiveTap {
    /// Starts the server thread; returns once the server listens (or failed to).
    /// `on_thread_start` runs first on the server thread (e.g. to drop a real-time policy).
    ///
    /// # Errors
    /// [`VizError::InvalidSetting`], or [`VizError::Server`] if the port cannot be bound.
    pub fn start(settings: LiveSettings, on_thread_start: Option<fn()>) -> Result<Self, VizError> {
        settings.validate()?;
        let server_err = |reason: String| VizError::Server { port: settings.port, reason };
        let (tx, rx) = mpsc::channel::<Command>(settings.queue);
        let (ready_tx, ready_rx) = std::sync::mpsc::channel::<Result<u16, String>>();
        let port = settings.port;
        let thread = std::thread::Builder::new()
            .name("foxglove-live".into())
            .spawn(move || {
                if let Some(f) = on_thread_start {
                    f();
                }
                serve(port, rx, ready_tx);
            })
            .map_err(|e| server_err(e.to_string()))?;
        let port = match ready_rx.recv() {
            Ok(Ok(p)) => p,
            Ok(Err(e)) => {
                let _ = thread.join();
                return Err(server_err(e));
            }
            Err(_) => return Err(server_err("the server thread exited".into())),
        };
        Ok(Self {
            tx: Some(tx),
            thread: Some(thread),
            port,
            min_interval_ns: (1e9 / settings.rate_hz) as u64,
            latched_period: settings.latched_period,
            last_latched: Instant::now(),
            channels: Vec::new(),
            stats: Arc::new(LiveStats::default()),
        })
    }

    /// The port the server listens on (127.0.0.1).
    pub fn port(&self) -> u16 {
        self.port
    }

    /// The counters (live while the tap runs).
    pub fn stats(&self) -> Arc<LiveStats> {
        Arc::clone(&self.stats)
    }

    fn send(&self, channel: usize, log_time: u64, data: Vec<u8>) {
        let Some(tx) = &self.tx else { return };
        match tx.try_send(Command::Message { channel, log_time, data }) {
            Ok(()) => self.stats.sent.fetch_add(1, Ordering::Relaxed),
            Err(_) => self.stats.dropped.fetch_add(1, Ordering::Relaxed),
        };
    }
}

impl Tap for LiveTap {
    fn add_channel(&mut self, spec: &ChannelSpec) -> Result<usize, LogError> {
        let tx = self.tx.as_ref().ok_or_else(|| LogError::Tap("live server stopped".into()))?;
        let (reply_tx, reply_rx) = std::sync::mpsc::channel();
        tx.blocking_send(Command::Add(spec.clone(), reply_tx)).map_err(|_| LogError::Tap("live server stopped".into()))?;
        let id = reply_rx.recv().map_err(|_| LogError::Tap("live server stopped".into()))?.map_err(LogError::Tap)?;
        self.channels.push(ChannelState { latched: spec.latched, last_sent: None, last: None });
        Ok(id)
    }

    fn message(&mut self, channel: usize, log_time: u64, data: &[u8]) {
        let Some(state) = self.channels.get_mut(channel) else { return };
        if state.latched {
            state.last = Some((log_time, data.to_vec()));
        }
        if state.last_sent.is_some_and(|t| log_time.saturating_sub(t) < self.min_interval_ns) {
            self.stats.skipped.fetch_add(1, Ordering::Relaxed);
            return;
        }
        state.last_sent = Some(log_time);
        self.send(channel, log_time, data.to_vec());
    }

    fn idle(&mut self) {
        if self.last_latched.elapsed() < self.latched_period {
            return;
        }
        self.last_latched = Instant::now();
        let resend: Vec<(usize, u64, Vec<u8>)> =
            self.channels.iter().enumerate().filter_map(|(k, c)| c.last.as_ref().map(|(t, d)| (k, *t, d.clone()))).collect();
        for (k, t, d) in resend {
            self.send(k, t, d);
        }
    }
}

impl Drop for LiveTap {
    fn drop(&mut self) {
        self.tx = None; // the server thread sees the queue closed, stops the server and returns
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The server thread: a single-threaded tokio runtime running Foxglove's WebSocket server and
/// the loop that logs queued messages to its channels.
fn serve(port: u16, mut rx: mpsc::Receiver<Command>, ready: std::sync::mpsc::Sender<Result<u16, String>>) {
    let rt = match tokio::runtime::Builder::new_current_thread().enable_all().build() {
        Ok(rt) => rt,
        Err(e) => {
            let _ = ready.send(Err(format!("tokio runtime: {e}")));
            return;
        }
    };
    rt.block_on(async move {
        let ctx = Context::new();
        let server = match WebSocketServer::new().name("cassie-control").bind("127.0.0.1", port).context(&ctx).start().await {
            Ok(s) => s,
            Err(e) => {
                let _ = ready.send(Err(e.to_string()));
                return;
            }
        };
        let _ = ready.send(Ok(server.port()));
        let mut channels: Vec<Arc<RawChannel>> = Vec::new();
        while let Some(cmd) = rx.recv().await {
            match cmd {
                Command::Add(spec, reply) => {
                    let schema = Schema::new(spec.schema_name, spec.schema_encoding, spec.schema);
                    let built = ChannelBuilder::new(spec.topic)
                        .message_encoding(spec.message_encoding)
                        .schema(schema)
                        .context(&ctx)
                        .build_raw()
                        .map_err(|e| e.to_string());
                    let _ = reply.send(built.map(|c| {
                        channels.push(c);
                        channels.len() - 1
                    }));
                }
                Command::Message { channel, log_time, data } => {
                    if let Some(c) = channels.get(channel) {
                        c.log_with_meta(&data, PartialMetadata { log_time: Some(log_time) });
                    }
                }
            }
        }
        server.stop().wait().await;
    });
}
