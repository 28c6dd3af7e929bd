//! The status service: [`StatusMsg`] from the robot binary to operators (the `cassie-command
//! --status` CLI, Python's `StatusLink`, a GUI) over iceoryx2 (`{prefix}/status`).
//!
//! Newest-only, like robot-out: each subscriber keeps one unread sample and a newer one replaces
//! it. History 0: a subscriber that starts later gets the next status (the binary publishes every
//! 20 ms by default), never an old one. A subscriber that has read from the binary before keeps
//! its last unread sample after the binary exits, so an operator watching sees the final status
//! ([`crate::status::FLAG_FINAL`]).
//! Access is the shared-memory transport's (owner-only segments).

use super::shm::{Service, node, shm_err};
use super::{SetupError, TransportError};
use crate::status::StatusMsg;
use crate::transport::shm::ShmSettings;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::PortFactory as _;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;

/// Subscribers the service admits at once.
pub const STATUS_MAX_SUBSCRIBERS: usize = 8;

fn status_service(node: &Node<Service>, settings: &ShmSettings) -> Result<PortFactory<Service, StatusMsg, ()>, SetupError> {
    let name = ServiceName::new(&settings.status_name()).map_err(|e| shm_err("service name")(&e))?;
    node.service_builder(&name)
        .publish_subscribe::<StatusMsg>()
        .history_size(0)
        .subscriber_max_buffer_size(1)
        .enable_safe_overflow(true)
        .max_publishers(2)
        .max_subscribers(STATUS_MAX_SUBSCRIBERS)
        .open_or_create()
        .map_err(|e| shm_err("open_or_create")(&e))
}

/// The robot binary's end of `{prefix}/status`.
pub struct StatusPublisher {
    publisher: Publisher<Service, StatusMsg, ()>,
    service: PortFactory<Service, StatusMsg, ()>,
    _node: Node<Service>,
}

impl StatusPublisher {
    /// Opens (or creates) the status service of `settings`.
    pub fn new(settings: &ShmSettings) -> Result<Self, SetupError> {
        let node = node()?;
        let service = status_service(&node, settings)?;
        let publisher = service.publisher_builder().create().map_err(|e| shm_err("publisher")(&e))?;
        Ok(Self { publisher, service, _node: node })
    }

    /// Publishes `s`; returns how many subscribers it reached.
    pub fn publish(&mut self, s: &StatusMsg) -> Result<usize, TransportError> {
        let sample = self.publisher.loan_uninit().map_err(TransportError::ShmLoan)?;
        sample.write_payload(*s).send().map_err(TransportError::ShmSend)
    }

    /// Subscribers attached now.
    pub fn subscribers(&self) -> usize {
        self.service.dynamic_config().number_of_subscribers()
    }
}

/// An operator's end of `{prefix}/status`.
pub struct StatusSubscriber {
    subscriber: Subscriber<Service, StatusMsg, ()>,
    _service: PortFactory<Service, StatusMsg, ()>,
    _node: Node<Service>,
}

impl StatusSubscriber {
    /// Opens (or creates) the status service of `settings`.
    pub fn new(settings: &ShmSettings) -> Result<Self, SetupError> {
        let node = node()?;
        let service = status_service(&node, settings)?;
        let subscriber = service.subscriber_builder().buffer_size(1).create().map_err(|e| shm_err("subscriber")(&e))?;
        Ok(Self { subscriber, _service: service, _node: node })
    }

    /// The newest status not read yet (draining older ones), or `None`. Never blocks.
    pub fn latest(&mut self) -> Result<Option<StatusMsg>, TransportError> {
        let mut newest = None;
        while let Some(sample) = self.subscriber.receive().map_err(TransportError::ShmReceive)? {
            newest = Some(*sample);
        }
        Ok(newest)
    }
}
