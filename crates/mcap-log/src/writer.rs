//! The writer thread: drains every channel's queue, encodes records (JSON, or any [`Encoder`])
//! and writes MCAP chunks, closing and flushing a chunk every `flush_every` messages or
//! `flush_interval`; every message also goes to the [`Tap`], if there is one.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError};
use std::time::Instant;

use mcap::records::MessageHeader;

use crate::{ChannelSpec, Encoder, LogError, LoggerSettings, Tap};

/// The MCAP writer over the log file.
pub(crate) type McapWriter = mcap::Writer<BufWriter<File>>;

/// One queued record: producer-side sequence number, log time (ns) and the record.
pub(crate) type Item<R> = (u32, u64, R);

/// Counters shared by a channel's producer handle and the writer thread.
#[derive(Debug, Default)]
pub(crate) struct Counters {
    pub(crate) dropped: AtomicU64,
    pub(crate) written: AtomicU64,
}

/// Per-channel totals, as returned by [`crate::MultiLogger::finish`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChannelStats {
    /// The channel's topic (an encoder's first channel).
    pub topic: String,
    /// Records written (an encoder may write several messages per record).
    pub written: u64,
    /// Records dropped because the queue was full (or the writer had stopped).
    pub dropped: u64,
}

/// Where messages go: the MCAP file (if any) and the tap (if any).
pub(crate) struct Output {
    pub(crate) mcap: Option<McapWriter>,
    pub(crate) tap: Option<Box<dyn Tap>>,
}

/// A registered channel's ids: in the file and in the tap.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Ids {
    mcap: Option<u16>,
    tap: Option<usize>,
}

impl Output {
    /// Registers a channel (schema + channel in the file, and with the tap).
    pub(crate) fn register(&mut self, spec: &ChannelSpec) -> Result<Ids, LogError> {
        let mcap = match &mut self.mcap {
            Some(w) => {
                let schema = w.add_schema(&spec.schema_name, &spec.schema_encoding, &spec.schema)?;
                Some(w.add_channel(schema, &spec.topic, &spec.message_encoding, &BTreeMap::new())?)
            }
            None => None,
        };
        let tap = match &mut self.tap {
            Some(t) => Some(t.add_channel(spec)?),
            None => None,
        };
        Ok(Ids { mcap, tap })
    }

    fn write(&mut self, ids: Ids, sequence: u32, log_time: u64, data: &[u8]) -> Result<(), LogError> {
        if let (Some(w), Some(channel_id)) = (&mut self.mcap, ids.mcap) {
            let header = MessageHeader { channel_id, sequence, log_time, publish_time: log_time };
            w.write_to_known_channel(&header, data)?;
        }
        if let (Some(t), Some(id)) = (&mut self.tap, ids.tap) {
            t.message(id, log_time, data);
        }
        Ok(())
    }

    fn flush(&mut self) -> Result<(), LogError> {
        if let Some(w) = &mut self.mcap {
            w.flush()?;
        }
        Ok(())
    }
}

/// The type-erased consumer side of one channel.
pub(crate) trait Drain: Send {
    /// Writes the queued records, at most the queue's capacity of them (so a producer that never
    /// pauses cannot starve the other channels); returns how many messages.
    fn drain(&mut self, out: &mut Output) -> Result<usize, LogError>;
    fn stats(&self) -> ChannelStats;
}

pub(crate) struct Sink<R, E> {
    pub(crate) rx: Receiver<Item<R>>,
    pub(crate) ids: Vec<Ids>,
    pub(crate) encoder: E,
    pub(crate) topic: String,
    pub(crate) counters: Arc<Counters>,
    pub(crate) capacity: usize,
}

impl<R: Copy + Send + 'static, E: Encoder<R>> Drain for Sink<R, E> {
    fn drain(&mut self, out: &mut Output) -> Result<usize, LogError> {
        let mut n = 0;
        let mut records = 0;
        while records < self.capacity {
            let (sequence, log_time, record) = match self.rx.try_recv() {
                Ok(item) => item,
                Err(TryRecvError::Empty | TryRecvError::Disconnected) => break,
            };
            let ids = &self.ids;
            self.encoder.encode(&record, log_time, &mut |k, data| match ids.get(k) {
                Some(&id) => {
                    n += 1;
                    out.write(id, sequence, log_time, data)
                }
                None => Ok(()), // an encoder bug (index past its channels): skip the message
            })?;
            self.counters.written.fetch_add(1, Ordering::Relaxed);
            records += 1;
        }
        Ok(n)
    }

    fn stats(&self) -> ChannelStats {
        ChannelStats {
            topic: self.topic.clone(),
            written: self.counters.written.load(Ordering::Relaxed),
            dropped: self.counters.dropped.load(Ordering::Relaxed),
        }
    }
}

/// The writer thread's body. Returns after `stop` is set and every queue has been drained, having
/// written the summary and footer.
pub(crate) fn run(
    mut out: Output,
    mut sinks: Vec<Box<dyn Drain>>,
    settings: LoggerSettings,
    stop: Arc<AtomicBool>,
) -> Result<Vec<ChannelStats>, LogError> {
    let mut since_flush = 0usize;
    let mut last_flush = Instant::now();
    let result = loop {
        // Read the flag before draining: whatever was queued before `finish()` set it is at the
        // front of its queue (at most `capacity` records) and is written by this pass.
        let stopping = stop.load(Ordering::Acquire);
        let mut pass = 0;
        let mut failed = None;
        for sink in &mut sinks {
            match sink.drain(&mut out) {
                Ok(n) => pass += n,
                Err(e) => {
                    failed = Some(e);
                    break;
                }
            }
        }
        if let Some(e) = failed {
            break Err(e);
        }
        if let Some(t) = &mut out.tap {
            t.idle();
        }
        since_flush += pass;
        let due = since_flush >= settings.flush_every || (since_flush > 0 && last_flush.elapsed() >= settings.flush_interval);
        if due {
            if let Err(e) = out.flush() {
                break Err(e);
            }
            since_flush = 0;
            last_flush = Instant::now();
        }
        if stopping {
            break Ok(());
        }
        if pass == 0 {
            std::thread::sleep(settings.poll_interval);
        }
    };
    // Drop the receivers first: producers still holding a channel now see it disconnected and
    // count their records as dropped instead of queueing them into the void.
    let stats: Vec<ChannelStats> = sinks.iter().map(|s| s.stats()).collect();
    drop(sinks);
    result?;
    if let Some(mut w) = out.mcap.take() {
        w.finish()?;
    }
    Ok(stats)
}
