//! The producer side: [`LoggerBuilder`] registers channels, [`Channel`] is the tick's handle,
//! [`MultiLogger`] owns the writer thread; [`Logger`] is the one-channel shorthand.

use std::fs::File;
use std::io::{BufWriter, Write as _};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::mpsc::{SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;

use crate::writer::{self, ChannelStats, Counters, Drain, Item, Output, Sink};
use crate::{Encoder, JsonEncoder, LogError, LogRecord, LoggerSettings, Tap};

/// Totals of a finished log.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LogStats {
    /// Messages written, all channels.
    pub written: u64,
    /// Records dropped, all channels (zero in a healthy run).
    pub dropped: u64,
    /// Per-channel totals, in registration order.
    pub channels: Vec<ChannelStats>,
}

/// The tick's handle on one channel: a bounded, preallocated queue of `R`.
///
/// [`Channel::log`] copies the record into the queue and returns; it never blocks, allocates,
/// formats or makes a system call (the writer thread polls). It is `Send + Sync`.
pub struct Channel<R> {
    tx: SyncSender<Item<R>>,
    counters: Arc<Counters>,
    sequence: AtomicU32,
}

impl<R: Copy + Send + 'static> Channel<R> {
    /// Queues `record` with log time `t_ns` (nanoseconds; use one clock for every channel of a
    /// log, e.g. the controller's time since start). Returns `false`, and counts the record as
    /// dropped, when the queue is full or the writer has stopped.
    ///
    /// Each call takes the next MCAP sequence number, so dropped records show as gaps in the
    /// file's `sequence` field.
    #[inline]
    pub fn log(&self, t_ns: u64, record: &R) -> bool {
        let sequence = self.sequence.fetch_add(1, Ordering::Relaxed);
        match self.tx.try_send((sequence, t_ns, *record)) {
            Ok(()) => true,
            Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => {
                self.counters.dropped.fetch_add(1, Ordering::Relaxed);
                false
            }
        }
    }

    /// Records dropped so far on this channel.
    pub fn dropped(&self) -> u64 {
        self.counters.dropped.load(Ordering::Relaxed)
    }

    /// Messages of this channel written to the file so far (lags [`Channel::log`] by the queue).
    pub fn written(&self) -> u64 {
        self.counters.written.load(Ordering::Relaxed)
    }
}

/// Registers the channels of a log before its writer thread starts.
///
/// ```
/// # use mcap_log::{JsonObject, LogRecord, LoggerSettings, MultiLogger};
/// # #[derive(Clone, Copy)] struct Tick { t: f64 }
/// # impl LogRecord for Tick {
/// #     const TOPIC: &'static str = "/tick"; const SCHEMA_NAME: &'static str = "Tick";
/// #     fn json_schema() -> &'static str { r#"{"type":"object"}"# }
/// #     fn write_json(&self, out: &mut Vec<u8>) { JsonObject::new(out).f64("t", self.t).end(); }
/// # }
/// # #[derive(Clone, Copy)] struct Gains { kp: f64 }
/// # impl LogRecord for Gains {
/// #     const TOPIC: &'static str = "/gains"; const SCHEMA_NAME: &'static str = "Gains";
/// #     fn json_schema() -> &'static str { r#"{"type":"object"}"# }
/// #     fn write_json(&self, out: &mut Vec<u8>) { JsonObject::new(out).f64("kp", self.kp).end(); }
/// # }
/// # let path = std::env::temp_dir().join(format!("mcap-log-doc-{}.mcap", std::process::id()));
/// let mut builder = MultiLogger::builder(&path, LoggerSettings::default())?;
/// let ticks = builder.channel::<Tick>()?;
/// let gains = builder.channel_with_capacity::<Gains>(16)?; // rare: a small queue
/// let logger = builder.start()?;
/// gains.log(0, &Gains { kp: 65.0 });
/// for k in 0..1000_u64 {
///     ticks.log(k * 1_000_000, &Tick { t: k as f64 * 1e-3 }); // 1 kHz
/// }
/// let stats = logger.finish()?;
/// assert_eq!((stats.written, stats.dropped), (1001, 0));
/// # std::fs::remove_file(&path).ok();
/// # Ok::<(), mcap_log::LogError>(())
/// ```
pub struct LoggerBuilder {
    path: Option<PathBuf>,
    settings: LoggerSettings,
    out: Output,
    sinks: Vec<Box<dyn Drain>>,
    topics: Vec<String>,
    on_start: Option<fn()>,
}

impl LoggerBuilder {
    /// Registers record type `R` as a channel with the default queue capacity.
    ///
    /// # Errors
    /// [`LogError::DuplicateTopic`] if `R::TOPIC` is taken; [`LogError::Mcap`] on a write error.
    pub fn channel<R: LogRecord>(&mut self) -> Result<Channel<R>, LogError> {
        self.channel_with_capacity(self.settings.capacity)
    }

    /// Registers record type `R` as a channel whose queue holds `capacity` records.
    ///
    /// # Errors
    /// As [`LoggerBuilder::channel`]; [`LogError::InvalidSetting`] if `capacity` is 0.
    pub fn channel_with_capacity<R: LogRecord>(&mut self, capacity: usize) -> Result<Channel<R>, LogError> {
        self.channel_with_encoder(capacity, JsonEncoder::new())
    }

    /// Registers record type `R` with an [`Encoder`] that turns each record into messages on
    /// its [`Encoder::channels`] (on the writer thread), and writes its attachments now.
    ///
    /// # Errors
    /// [`LogError::InvalidSetting`] if `capacity` is 0 or the encoder has no channel,
    /// [`LogError::DuplicateTopic`], [`LogError::Mcap`], [`LogError::Tap`].
    pub fn channel_with_encoder<R: Copy + Send + 'static, E: Encoder<R>>(
        &mut self,
        capacity: usize,
        encoder: E,
    ) -> Result<Channel<R>, LogError> {
        if capacity == 0 {
            return Err(LogError::InvalidSetting("capacity"));
        }
        let specs = encoder.channels();
        let Some(first) = specs.first() else {
            return Err(LogError::InvalidSetting("encoder channels"));
        };
        let topic = first.topic.clone();
        for (k, spec) in specs.iter().enumerate() {
            if self.topics.contains(&spec.topic) || specs[..k].iter().any(|s| s.topic == spec.topic) {
                return Err(LogError::DuplicateTopic(spec.topic.clone()));
            }
        }
        let ids = specs.iter().map(|spec| self.out.register(spec)).collect::<Result<Vec<_>, _>>()?;
        if let Some(w) = &mut self.out.mcap {
            for a in encoder.attachments() {
                w.attach(&mcap::Attachment { log_time: 0, create_time: 0, name: a.name, media_type: a.media_type, data: a.data.into() })?;
            }
        }
        // A bounded std channel is a preallocated ring of `capacity` slots: `try_send` only
        // writes a slot (checked by the counting-allocator test).
        let (tx, rx) = sync_channel(capacity);
        let counters = Arc::new(Counters::default());
        self.sinks.push(Box::new(Sink { rx, ids, encoder, topic, counters: Arc::clone(&counters), capacity }));
        self.topics.extend(specs.into_iter().map(|s| s.topic));
        Ok(Channel { tx, counters, sequence: AtomicU32::new(0) })
    }

    /// Runs `f` first on the writer thread (e.g. to drop a real-time scheduling policy that the
    /// thread would inherit from the control loop's).
    pub fn on_writer_start(&mut self, f: fn()) -> &mut Self {
        self.on_start = Some(f);
        self
    }

    /// Writes the schemas and channels to disk and spawns the writer thread.
    ///
    /// # Errors
    /// [`LogError::Mcap`] if flushing fails, [`LogError::Spawn`] if the thread cannot start.
    pub fn start(self) -> Result<MultiLogger, LogError> {
        let Self { path, settings, mut out, sinks, on_start, .. } = self;
        if let Some(w) = &mut out.mcap {
            w.flush()?; // a killed process leaves at least the header, schemas and channels
        }
        let stop = Arc::new(AtomicBool::new(false));
        let thread_stop = Arc::clone(&stop);
        let file = path.as_ref().and_then(|p| p.file_name()).map(|n| n.to_string_lossy().into_owned());
        let name = format!("mcap-log {}", file.as_deref().unwrap_or("(tap)"));
        let thread = std::thread::Builder::new()
            .name(name)
            .spawn(move || {
                if let Some(f) = on_start {
                    f();
                }
                writer::run(out, sinks, settings, thread_stop)
            })
            .map_err(LogError::Spawn)?;
        Ok(MultiLogger { thread: Some(thread), stop, path })
    }
}

/// A log of any number of channels, written by its own thread. [`MultiLogger::finish`] (or
/// `Drop`) drains the queues and writes the MCAP summary and footer.
pub struct MultiLogger {
    thread: Option<JoinHandle<Result<Vec<ChannelStats>, LogError>>>,
    stop: Arc<AtomicBool>,
    path: Option<PathBuf>,
}

impl MultiLogger {
    /// Creates the file at `path` (truncating it) and returns a builder for its channels.
    ///
    /// # Errors
    /// [`LogError::InvalidSetting`], [`LogError::Create`], or [`LogError::Mcap`] if the header
    /// cannot be written.
    pub fn builder(path: impl AsRef<Path>, settings: LoggerSettings) -> Result<LoggerBuilder, LogError> {
        Self::builder_with(Some(path.as_ref()), settings, None)
    }

    /// As [`MultiLogger::builder`], with an optional file (`None`: no file, e.g. only a live
    /// view) and an optional [`Tap`] that sees every message written.
    ///
    /// # Errors
    /// As [`MultiLogger::builder`].
    pub fn builder_with(path: Option<&Path>, settings: LoggerSettings, tap: Option<Box<dyn Tap>>) -> Result<LoggerBuilder, LogError> {
        settings.validate()?;
        let Some(path) = path else {
            return Ok(LoggerBuilder {
                path: None,
                settings,
                out: Output { mcap: None, tap },
                sinks: Vec::new(),
                topics: Vec::new(),
                on_start: None,
            });
        };
        let path = path.to_path_buf();
        let file = File::create(&path).map_err(|source| LogError::Create { path: path.clone(), source })?;
        let mut out = BufWriter::with_capacity(1 << 16, file);
        out.flush().map_err(|source| LogError::Create { path: path.clone(), source })?;
        let options = mcap::WriteOptions::new()
            .profile("")
            .library(concat!("cassie-control mcap-log ", env!("CARGO_PKG_VERSION")))
            .compression(None)
            .chunk_size(Some(settings.chunk_size))
            // Buffered chunks: a chunk reaches the file only whole, so a process killed at any
            // moment leaves complete chunks followed by nothing (never a half-written chunk
            // with placeholder lengths).
            .disable_seeking(true);
        let writer = options.create(out)?;
        Ok(LoggerBuilder {
            path: Some(path),
            settings,
            out: Output { mcap: Some(writer), tap },
            sinks: Vec::new(),
            topics: Vec::new(),
            on_start: None,
        })
    }

    /// The log file's path (`None` without a file).
    pub fn path(&self) -> Option<&Path> {
        self.path.as_deref()
    }

    /// Stops the writer after it has written every record queued so far, writes the summary and
    /// footer and returns the totals. Channels still alive afterwards drop what they log.
    ///
    /// # Errors
    /// The writer thread's first error ([`LogError::Mcap`]), or [`LogError::WriterPanicked`].
    pub fn finish(mut self) -> Result<LogStats, LogError> {
        self.stop_and_join()
    }

    fn stop_and_join(&mut self) -> Result<LogStats, LogError> {
        self.stop.store(true, Ordering::Release);
        let Some(thread) = self.thread.take() else {
            return Err(LogError::WriterPanicked); // unreachable: only finish()/drop() join
        };
        let channels = thread.join().map_err(|_| LogError::WriterPanicked)??;
        Ok(LogStats { written: channels.iter().map(|c| c.written).sum(), dropped: channels.iter().map(|c| c.dropped).sum(), channels })
    }
}

impl Drop for MultiLogger {
    fn drop(&mut self) {
        if self.thread.is_some() {
            let _ = self.stop_and_join();
        }
    }
}

/// A log with one channel of `R`: the shorthand for [`MultiLogger`] + one [`Channel`].
///
/// ```
/// # use mcap_log::{JsonObject, LogRecord, Logger, LoggerSettings};
/// # #[derive(Clone, Copy)] struct Tick { t: f64 }
/// # impl LogRecord for Tick {
/// #     const TOPIC: &'static str = "/tick"; const SCHEMA_NAME: &'static str = "Tick";
/// #     fn json_schema() -> &'static str { r#"{"type":"object"}"# }
/// #     fn write_json(&self, out: &mut Vec<u8>) { JsonObject::new(out).f64("t", self.t).end(); }
/// # }
/// # let path = std::env::temp_dir().join(format!("mcap-log-doc1-{}.mcap", std::process::id()));
/// let logger = Logger::<Tick>::create(&path, LoggerSettings { capacity: 1024, ..Default::default() })?;
/// assert!(logger.log(1_000_000, &Tick { t: 1e-3 }));
/// let stats = logger.finish()?;
/// assert_eq!(stats.written, 1);
/// # std::fs::remove_file(&path).ok();
/// # Ok::<(), mcap_log::LogError>(())
/// ```
pub struct Logger<R> {
    channel: Channel<R>,
    inner: MultiLogger,
}

impl<R: LogRecord> Logger<R> {
    /// Creates the file, registers `R`'s channel and spawns the writer thread.
    ///
    /// # Errors
    /// As [`MultiLogger::builder`] and [`LoggerBuilder::start`].
    pub fn create(path: impl AsRef<Path>, settings: LoggerSettings) -> Result<Self, LogError> {
        let mut builder = MultiLogger::builder(path, settings)?;
        let channel = builder.channel::<R>()?;
        Ok(Self { channel, inner: builder.start()? })
    }
}

impl<R: Copy + Send + 'static> Logger<R> {
    /// A one-channel log whose records go through `encoder` (see
    /// [`LoggerBuilder::channel_with_encoder`]), to an optional file and an optional [`Tap`].
    ///
    /// # Errors
    /// As [`MultiLogger::builder_with`], [`LoggerBuilder::channel_with_encoder`] and
    /// [`LoggerBuilder::start`].
    pub fn with_encoder<E: Encoder<R>>(
        path: Option<&Path>,
        settings: LoggerSettings,
        tap: Option<Box<dyn Tap>>,
        encoder: E,
    ) -> Result<Self, LogError> {
        let mut builder = MultiLogger::builder_with(path, settings, tap)?;
        let channel = builder.channel_with_encoder(settings.capacity, encoder)?;
        Ok(Self { channel, inner: builder.start()? })
    }

    /// See [`Channel::log`].
    #[inline]
    pub fn log(&self, t_ns: u64, record: &R) -> bool {
        self.channel.log(t_ns, record)
    }

    /// Records dropped so far.
    pub fn dropped(&self) -> u64 {
        self.channel.dropped()
    }

    /// Messages written to the file so far.
    pub fn written(&self) -> u64 {
        self.channel.written()
    }

    /// The channel handle, e.g. to hand to the control loop's thread.
    pub fn channel(&self) -> &Channel<R> {
        &self.channel
    }

    /// See [`MultiLogger::finish`].
    ///
    /// # Errors
    /// As [`MultiLogger::finish`].
    pub fn finish(self) -> Result<LogStats, LogError> {
        self.inner.finish()
    }
}
