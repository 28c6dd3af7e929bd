//! The writer thread: drains every channel's queue, serialises records to JSON and writes MCAP
//! chunks, closing and flushing a chunk every `flush_every` messages or `flush_interval`.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError};
use std::time::Instant;

use mcap::records::MessageHeader;

use crate::{LogError, LogRecord, LoggerSettings};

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
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ChannelStats {
    /// The channel's topic.
    pub topic: &'static str,
    /// Messages written to the file.
    pub written: u64,
    /// Records dropped because the queue was full (or the writer had stopped).
    pub dropped: u64,
}

/// The type-erased consumer side of one channel.
pub(crate) trait Drain: Send {
    /// Writes the queued records, at most the queue's capacity of them (so a producer that never
    /// pauses cannot starve the other channels); returns how many.
    fn drain(&mut self, w: &mut McapWriter, buf: &mut Vec<u8>) -> Result<usize, LogError>;
    fn stats(&self) -> ChannelStats;
}

pub(crate) struct Sink<R: LogRecord> {
    pub(crate) rx: Receiver<Item<R>>,
    pub(crate) channel_id: u16,
    pub(crate) counters: Arc<Counters>,
    pub(crate) capacity: usize,
}

impl<R: LogRecord> Sink<R> {
    /// Registers `R`'s schema and channel in the file.
    pub(crate) fn register(w: &mut McapWriter) -> Result<u16, LogError> {
        let schema = w.add_schema(R::SCHEMA_NAME, "jsonschema", R::json_schema().as_bytes())?;
        Ok(w.add_channel(schema, R::TOPIC, "json", &BTreeMap::new())?)
    }
}

impl<R: LogRecord> Drain for Sink<R> {
    fn drain(&mut self, w: &mut McapWriter, buf: &mut Vec<u8>) -> Result<usize, LogError> {
        let mut n = 0;
        while n < self.capacity {
            let (sequence, log_time, record) = match self.rx.try_recv() {
                Ok(item) => item,
                Err(TryRecvError::Empty | TryRecvError::Disconnected) => break,
            };
            buf.clear();
            record.write_json(buf);
            let header = MessageHeader { channel_id: self.channel_id, sequence, log_time, publish_time: log_time };
            w.write_to_known_channel(&header, buf)?;
            self.counters.written.fetch_add(1, Ordering::Relaxed);
            n += 1;
        }
        Ok(n)
    }

    fn stats(&self) -> ChannelStats {
        ChannelStats {
            topic: R::TOPIC,
            written: self.counters.written.load(Ordering::Relaxed),
            dropped: self.counters.dropped.load(Ordering::Relaxed),
        }
    }
}

/// The writer thread's body. Returns after `stop` is set and every queue has been drained, having
/// written the summary and footer.
pub(crate) fn run(
    mut w: McapWriter,
    mut sinks: Vec<Box<dyn Drain>>,
    settings: LoggerSettings,
    stop: Arc<AtomicBool>,
) -> Result<Vec<ChannelStats>, LogError> {
    let mut buf = Vec::with_capacity(4096);
    let mut since_flush = 0usize;
    let mut last_flush = Instant::now();
    let result = loop {
        // Read the flag before draining: whatever was queued before `finish()` set it is at the
        // front of its queue (at most `capacity` records) and is written by this pass.
        let stopping = stop.load(Ordering::Acquire);
        let mut pass = 0;
        let mut failed = None;
        for sink in &mut sinks {
            match sink.drain(&mut w, &mut buf) {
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
        since_flush += pass;
        let due = since_flush >= settings.flush_every || (since_flush > 0 && last_flush.elapsed() >= settings.flush_interval);
        if due {
            if let Err(e) = w.flush() {
                break Err(e.into());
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
    w.finish()?;
    Ok(stats)
}
