//! The operator command service: [`CommandMsg`] from an operator (a CLI, a GUI, a test) to the
//! robot binary, over iceoryx2 (`{prefix}/command`, next to `robot_out`/`robot_in`) or an
//! in-process mock.
//!
//! Unlike robot-out, commands are **not** newest-only: a re-arm request followed quickly by a
//! plain velocity command must both arrive, in order. The service keeps up to
//! [`COMMAND_QUEUE`] unread messages per subscriber (the oldest is dropped beyond that) and the
//! receiver drains them one by one. History 0: a subscriber started later never sees an old
//! command (a new robot binary must not find a stale re-arm request waiting).
//!
//! Access is the shared-memory transport's: iceoryx2 segments are owner-only (mode 0600), so only
//! processes of the running user can publish commands. Payload type safety is iceoryx2's: the
//! service records [`CommandMsg`]'s type name, size and alignment, and opening it with any other
//! layout fails ([`SetupError::Shm`] at `open_or_create`).

use super::shm::{Service, node, shm_err};
use super::{SetupError, TransportError};
use crate::command::{CommandLimits, CommandMsg, validate_command};
use crate::transport::shm::ShmSettings;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::PortFactory as _;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;
use std::collections::VecDeque;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{SystemTime, UNIX_EPOCH};

/// Unread commands kept per subscriber (iceoryx2 buffer size; the mock's capacity).
pub const COMMAND_QUEUE: usize = 16;
/// Publishers the service admits at once (CLI, Python, GUI, …).
pub const COMMAND_MAX_PUBLISHERS: usize = 8;

/// Counters of a command receiver (since construction).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CommandStats {
    /// Messages taken from the service, valid or not.
    pub received: u64,
    /// Messages that failed [`validate_command`].
    pub invalid: u64,
}

/// The robot's end: commands in arrival order.
pub trait CommandReceiver {
    /// The oldest unread command, validated against the receiver's limits; `Ok(None)` if none is
    /// waiting. An invalid one is [`TransportError::InvalidCommand`] (and counted); call again
    /// for the next. Never blocks.
    fn recv_command(&mut self) -> Result<Option<CommandMsg>, TransportError>;
    /// Counters.
    fn command_stats(&self) -> CommandStats;
}

/// The operator's end.
pub trait CommandSender {
    /// Publishes `c` as is (no validation: the receiver validates). Returns how many receivers
    /// it was delivered to (0: no robot binary is listening).
    fn send_command(&mut self, c: &CommandMsg) -> Result<usize, TransportError>;
}

fn accept(stats: &mut CommandStats, limits: &CommandLimits, c: CommandMsg) -> Result<Option<CommandMsg>, TransportError> {
    stats.received += 1;
    match validate_command(&c, limits) {
        Ok(()) => Ok(Some(c)),
        Err(error) => {
            stats.invalid += 1;
            Err(TransportError::InvalidCommand { error, seq: c.seq })
        }
    }
}

fn command_service(node: &Node<Service>, settings: &ShmSettings) -> Result<PortFactory<Service, CommandMsg, ()>, SetupError> {
    let name = ServiceName::new(&settings.command_name()).map_err(|e| shm_err("service name")(&e))?;
    node.service_builder(&name)
        .publish_subscribe::<CommandMsg>()
        .history_size(0)
        .subscriber_max_buffer_size(COMMAND_QUEUE)
        .enable_safe_overflow(true)
        .max_publishers(COMMAND_MAX_PUBLISHERS)
        .max_subscribers(2)
        .open_or_create()
        .map_err(|e| shm_err("open_or_create")(&e))
}

/// The robot binary's end of `{prefix}/command` over iceoryx2.
pub struct CommandSubscriber {
    subscriber: Subscriber<Service, CommandMsg, ()>,
    _service: PortFactory<Service, CommandMsg, ()>,
    _node: Node<Service>,
    limits: CommandLimits,
    stats: CommandStats,
}

impl CommandSubscriber {
    /// Opens (or creates) the command service of `settings`; received commands are validated
    /// against `limits`.
    pub fn new(settings: &ShmSettings, limits: CommandLimits) -> Result<Self, SetupError> {
        let node = node()?;
        let service = command_service(&node, settings)?;
        let subscriber = service.subscriber_builder().buffer_size(COMMAND_QUEUE).create().map_err(|e| shm_err("subscriber")(&e))?;
        Ok(Self { subscriber, _service: service, _node: node, limits, stats: CommandStats::default() })
    }
}

impl CommandReceiver for CommandSubscriber {
    fn recv_command(&mut self) -> Result<Option<CommandMsg>, TransportError> {
        match self.subscriber.receive().map_err(TransportError::ShmReceive)? {
            None => Ok(None),
            Some(sample) => {
                let c = *sample;
                drop(sample);
                accept(&mut self.stats, &self.limits, c)
            }
        }
    }
    fn command_stats(&self) -> CommandStats {
        self.stats
    }
}

/// An operator's end of `{prefix}/command` over iceoryx2.
pub struct CommandPublisher {
    publisher: Publisher<Service, CommandMsg, ()>,
    service: PortFactory<Service, CommandMsg, ()>,
    _node: Node<Service>,
    last_seq: u64,
}

impl CommandPublisher {
    /// Opens (or creates) the command service of `settings`.
    pub fn new(settings: &ShmSettings) -> Result<Self, SetupError> {
        let node = node()?;
        let service = command_service(&node, settings)?;
        let publisher = service.publisher_builder().create().map_err(|e| shm_err("publisher")(&e))?;
        Ok(Self { publisher, service, _node: node, last_seq: 0 })
    }

    /// The next sequence number: nanoseconds since the UNIX epoch, or the previous one plus one
    /// if the clock has not advanced (strictly increasing for this publisher).
    pub fn next_seq(&mut self) -> u64 {
        let now = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX));
        self.last_seq = now.max(self.last_seq.saturating_add(1));
        self.last_seq
    }

    /// Subscribers currently attached to the service (robot binaries listening on this prefix).
    pub fn receivers(&self) -> usize {
        self.service.dynamic_config().number_of_subscribers()
    }
}

impl CommandSender for CommandPublisher {
    fn send_command(&mut self, c: &CommandMsg) -> Result<usize, TransportError> {
        let sample = self.publisher.loan_uninit().map_err(TransportError::ShmLoan)?;
        sample.write_payload(*c).send().map_err(TransportError::ShmSend)
    }
}

#[derive(Default)]
struct Queue {
    items: VecDeque<CommandMsg>,
    overflowed: u64,
}

type SharedQueue = Arc<Mutex<Queue>>;

fn lock(q: &SharedQueue) -> MutexGuard<'_, Queue> {
    q.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// The mock receiver (in-process, [`COMMAND_QUEUE`] deep like the service).
pub struct MockCommandReceiver {
    queue: SharedQueue,
    limits: CommandLimits,
    stats: CommandStats,
}

/// The mock sender.
#[derive(Clone)]
pub struct MockCommandSender {
    queue: SharedQueue,
}

/// A connected mock sender/receiver pair; the receiver validates against `limits`.
pub fn mock_pair(limits: CommandLimits) -> (MockCommandSender, MockCommandReceiver) {
    let queue: SharedQueue = Arc::new(Mutex::new(Queue { items: VecDeque::with_capacity(COMMAND_QUEUE), overflowed: 0 }));
    (MockCommandSender { queue: queue.clone() }, MockCommandReceiver { queue, limits, stats: CommandStats::default() })
}

impl CommandSender for MockCommandSender {
    fn send_command(&mut self, c: &CommandMsg) -> Result<usize, TransportError> {
        let mut q = lock(&self.queue);
        if q.items.len() == COMMAND_QUEUE {
            q.items.pop_front();
            q.overflowed += 1;
        }
        q.items.push_back(*c);
        Ok(1)
    }
}

impl CommandReceiver for MockCommandReceiver {
    fn recv_command(&mut self) -> Result<Option<CommandMsg>, TransportError> {
        let next = lock(&self.queue).items.pop_front();
        match next {
            None => Ok(None),
            Some(c) => accept(&mut self.stats, &self.limits, c),
        }
    }
    fn command_stats(&self) -> CommandStats {
        self.stats
    }
}
