//! The binary's status for operators: the loop stores a [`StatusMsg`] in a [`StatusSlot`] after
//! every packet (a `try_lock` and a copy: no allocation, never waits), and a publisher thread
//! ([`StatusThread`]) publishes the slot's content on `{prefix}/status` every period. iceoryx2's
//! send allocates a little, so it stays off the control thread.

use cassie_io::status::FLAG_FINAL;
use cassie_io::{ShmSettings, StatusMsg, StatusPublisher};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use thread_priority::ThreadPriority;
use thread_priority::unix::{NormalThreadSchedulePolicy, ThreadSchedulePolicy, set_thread_priority_and_policy, thread_native_id};

/// The newest status, shared between the loop and the publisher thread.
#[derive(Clone, Default)]
pub struct StatusSlot(Arc<Mutex<StatusMsg>>);

impl StatusSlot {
    /// An empty slot (allocates once).
    pub fn new() -> Self {
        Self::default()
    }

    /// Replaces the content unless the publisher holds the lock right now (then this update is
    /// skipped: the next packet's comes 0.5 ms later). Returns whether it was stored.
    pub fn store(&self, s: &StatusMsg) -> bool {
        match self.0.try_lock() {
            Ok(mut g) => {
                *g = *s;
                true
            }
            // A panic while the lock was held (the publisher thread): the content is plain data,
            // still the operators' best view, so keep storing.
            Err(std::sync::TryLockError::Poisoned(p)) => {
                *p.into_inner() = *s;
                true
            }
            Err(std::sync::TryLockError::WouldBlock) => false,
        }
    }

    /// Marks the content final (the binary is exiting), waiting for the lock.
    pub fn mark_final(&self) {
        self.0.lock().unwrap_or_else(PoisonError::into_inner).flags |= FLAG_FINAL;
    }

    /// A copy of the content.
    pub fn load(&self) -> StatusMsg {
        *self.0.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

/// What the publisher thread did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StatusStats {
    /// Statuses published.
    pub published: u64,
    /// Publications that failed (loan or send errors).
    pub errors: u64,
    /// The thread runs under SCHED_OTHER (it dropped the real-time policy it inherited).
    pub normal_policy: bool,
}

/// Where the publisher thread sends each status: the iceoryx2 service, or a test's sink.
pub trait StatusSink {
    /// Publishes one status; false if that failed.
    fn publish(&mut self, s: &StatusMsg) -> bool;
}

impl StatusSink for StatusPublisher {
    fn publish(&mut self, s: &StatusMsg) -> bool {
        StatusPublisher::publish(self, s).is_ok()
    }
}

/// The publisher thread of `{prefix}/status`.
pub struct StatusThread {
    stop: Arc<AtomicBool>,
    handle: JoinHandle<StatusStats>,
}

impl StatusThread {
    /// Opens the service of `settings` on a new thread and publishes `slot` every `period`
    /// (numbering the publications 1, 2, … in `seq`). Fails if the service cannot be opened.
    pub fn spawn(settings: &ShmSettings, slot: StatusSlot, period: Duration) -> Result<Self, String> {
        let settings = settings.clone();
        Self::spawn_with(move || StatusPublisher::new(&settings).map_err(|e| e.to_string()), slot, period)
    }

    /// As [`StatusThread::spawn`], publishing to the sink that `make` opens on the new thread.
    pub fn spawn_with<S: StatusSink>(
        make: impl FnOnce() -> Result<S, String> + Send + 'static,
        slot: StatusSlot,
        period: Duration,
    ) -> Result<Self, String> {
        let stop = Arc::new(AtomicBool::new(false));
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let stop_t = Arc::clone(&stop);
        let handle = std::thread::Builder::new()
            .name("status".into())
            .spawn(move || {
                // Threads inherit the binary's policy (SCHED_FIFO under `chrt`): this one must
                // never compete with the control loop on its core, so it drops to SCHED_OTHER.
                let demoted = set_thread_priority_and_policy(
                    thread_native_id(),
                    ThreadPriority::Min,
                    ThreadSchedulePolicy::Normal(NormalThreadSchedulePolicy::Other),
                )
                .is_ok();
                // iceoryx2 ports stay on the thread that created them.
                let mut publisher = match make() {
                    Ok(p) => {
                        let _ = ready_tx.send(Ok(()));
                        p
                    }
                    Err(e) => {
                        let _ = ready_tx.send(Err(e));
                        return StatusStats::default();
                    }
                };
                let mut stats = StatusStats { normal_policy: demoted, ..StatusStats::default() };
                let mut publish = |stats: &mut StatusStats| {
                    let mut s = slot.load();
                    s.seq = stats.published + stats.errors + 1;
                    if publisher.publish(&s) {
                        stats.published += 1;
                    } else {
                        stats.errors += 1;
                    }
                };
                let mut next = Instant::now();
                while !stop_t.load(Ordering::Relaxed) {
                    publish(&mut stats);
                    next += period;
                    let now = Instant::now();
                    if next > now {
                        std::thread::sleep(next - now);
                    } else {
                        next = now;
                    }
                }
                publish(&mut stats); // the final status
                stats
            })
            .map_err(|e| format!("status thread: {e}"))?;
        match ready_rx.recv() {
            Ok(Ok(())) => Ok(Self { stop, handle }),
            Ok(Err(e)) => Err(format!("status service: {e}")),
            Err(_) => Err("status thread exited during set-up".into()),
        }
    }

    /// The thread has ended (it panicked, or `finish` was called).
    pub fn is_finished(&self) -> bool {
        self.handle.is_finished()
    }

    /// Publishes the slot once more (mark it final first) and stops the thread (a thread that
    /// panicked gives the default, all-zero stats).
    pub fn finish(self) -> StatusStats {
        self.stop.store(true, Ordering::Relaxed);
        self.handle.join().unwrap_or_default()
    }
}

/// `s` as one JSON object (names for the codes and flags), as `cassie-command --status` prints it.
pub fn status_json(s: &StatusMsg) -> String {
    use cassie_io::status::{FLAG_COMMAND_REJECTED, FLAG_COMMAND_SERVICE, FLAG_CONTACT_LEFT, FLAG_CONTACT_RIGHT, FLAG_GOOD};
    format!(
        "{{\"seq\":{},\"t\":{:.4},\"mode\":\"{}\",\"reason\":\"{}\",\"command\":[{},{},{}],\"packets\":{},\"bad\":{},\
\"watchdog\":{},\"controller_ticks\":{},\"qp_fallback\":{},\"commands_accepted\":{},\"commands_rejected\":{},\
\"latency_median_us\":{:.1},\"latency_p999_us\":{:.1},\"deadline_misses\":{},\"command_service\":{},\"contacts\":[{},{}],\
\"good\":{},\"command_rejected\":{},\"final\":{}}}",
        s.seq,
        s.t,
        s.mode_name(),
        s.reason_name(),
        s.command[0],
        s.command[1],
        s.command[2],
        s.packets,
        s.bad,
        s.watchdog,
        s.controller_ticks,
        s.qp_fallback,
        s.commands_accepted,
        s.commands_rejected,
        s.latency_median_us,
        s.latency_p999_us,
        s.deadline_misses,
        s.has(FLAG_COMMAND_SERVICE),
        s.has(FLAG_CONTACT_LEFT),
        s.has(FLAG_CONTACT_RIGHT),
        s.has(FLAG_GOOD),
        s.has(FLAG_COMMAND_REJECTED),
        s.has(FLAG_FINAL),
    )
}
