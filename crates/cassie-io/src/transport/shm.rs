//! Shared memory through iceoryx2 publish/subscribe (zero-copy, no daemon).
//!
//! Two services per link, named `{prefix}/robot_out` ([`RobotOutMsg`], robot → controller) and
//! `{prefix}/robot_in` ([`RobotInMsg`], controller → robot). Each carries Agility's 2-byte header
//! so sequence checks work exactly as over UDP. Sending is loan → write → send; receiving drains
//! the subscriber and keeps the newest sample. QoS: history 0 (a late subscriber never sees an
//! old sample), subscriber buffer 1 with safe overflow (the newest sample replaces an unread one).
//!
//! **Access**: iceoryx2 creates its segments and static files under `/dev/shm` and its temp dir
//! with owner-only permissions (mode 0600 on this machine, checked by
//! `tests/transport.rs::shm_segments_are_owner_only`), so only processes of the running user can
//! open the services. Names are global on the machine: use a unique prefix per robot/test.
//!
//! **Soundness**: a subscriber copies each sample out of memory that any process of the user can
//! write. Every field of [`RobotOutMsg`] and [`RobotInMsg`] is an integer or a float (C `bool`s
//! are [`crate::types::Flag`] bytes, validated after the copy), so any bytes there are a valid
//! Rust value: no undefined behaviour, only a validation error.

use super::{ControllerTransport, Link, LinkStats, Received, RobotTransport, SetupError, TransportError};
use crate::seq::PacketHeader;
use crate::types::{CassieOut, CassieUserIn};
use crate::validate::{OutLimits, validate_out, validate_user_in};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;

/// Robot → controller sample.
#[repr(C)]
// The ZeroCopySend derive is an `unsafe impl` of a marker trait: sound for this `#[repr(C)]`
// message of integers and floats only (no pointers, no heap).
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
pub struct RobotOutMsg {
    /// Agility header.
    pub header: PacketHeader,
    /// Robot output.
    pub out: CassieOut,
}

/// Controller → robot sample.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
pub struct RobotInMsg {
    /// Agility header.
    pub header: PacketHeader,
    /// Command.
    pub user_in: CassieUserIn,
}

/// Service naming. Plain data.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ShmSettings {
    /// Service name prefix; default `"cassie"`.
    pub prefix: String,
}

impl Default for ShmSettings {
    fn default() -> Self {
        Self { prefix: "cassie".into() }
    }
}

impl ShmSettings {
    /// Settings with the given prefix.
    pub fn with_prefix(prefix: impl Into<String>) -> Self {
        Self { prefix: prefix.into() }
    }
    /// Name of the robot → controller service.
    pub fn robot_out_name(&self) -> String {
        format!("{}/robot_out", self.prefix)
    }
    /// Name of the controller → robot service.
    pub fn robot_in_name(&self) -> String {
        format!("{}/robot_in", self.prefix)
    }
    /// Name of the operator → robot command service ([`crate::CommandMsg`]).
    pub fn command_name(&self) -> String {
        format!("{}/command", self.prefix)
    }
    /// Name of the robot → operator status service ([`crate::StatusMsg`]).
    pub fn status_name(&self) -> String {
        format!("{}/status", self.prefix)
    }
}

pub(crate) fn shm_err(op: &'static str) -> impl FnOnce(&dyn core::fmt::Debug) -> SetupError {
    move |e| SetupError::Shm { op, detail: format!("{e:?}") }
}

pub(crate) type Service = ipc::Service;

pub(crate) fn node() -> Result<Node<Service>, SetupError> {
    // Signals stay with the application (the robot binary installs its own SIGINT handling).
    NodeBuilder::new().signal_handling_mode(SignalHandlingMode::Disabled).create::<Service>().map_err(|e| shm_err("node")(&e))
}

fn service<T: ZeroCopySend + core::fmt::Debug + Copy + 'static>(
    node: &Node<Service>,
    name: &str,
) -> Result<PortFactory<Service, T, ()>, SetupError> {
    let name = ServiceName::new(name).map_err(|e| shm_err("service name")(&e))?;
    node.service_builder(&name)
        .publish_subscribe::<T>()
        .history_size(0)
        .subscriber_max_buffer_size(1)
        .enable_safe_overflow(true)
        .max_publishers(2)
        .max_subscribers(2)
        .open_or_create()
        .map_err(|e| shm_err("open_or_create")(&e))
}

/// One end: a publisher of `Tx` and a subscriber of `Rx`.
struct Ends<Tx: ZeroCopySend + core::fmt::Debug + Copy + 'static, Rx: ZeroCopySend + core::fmt::Debug + Copy + 'static> {
    publisher: Publisher<Service, Tx, ()>,
    subscriber: Subscriber<Service, Rx, ()>,
    _tx_service: PortFactory<Service, Tx, ()>,
    _rx_service: PortFactory<Service, Rx, ()>,
    _node: Node<Service>,
    link: Link,
}

impl<Tx: ZeroCopySend + core::fmt::Debug + Copy + 'static, Rx: ZeroCopySend + core::fmt::Debug + Copy + 'static> Ends<Tx, Rx> {
    fn new(tx_name: &str, rx_name: &str) -> Result<Self, SetupError> {
        let node = node()?;
        let tx_service = service::<Tx>(&node, tx_name)?;
        let rx_service = service::<Rx>(&node, rx_name)?;
        let publisher = tx_service.publisher_builder().create().map_err(|e| shm_err("publisher")(&e))?;
        let subscriber = rx_service.subscriber_builder().buffer_size(1).create().map_err(|e| shm_err("subscriber")(&e))?;
        Ok(Self { publisher, subscriber, _tx_service: tx_service, _rx_service: rx_service, _node: node, link: Link::default() })
    }

    fn send(&mut self, msg: Tx) -> Result<(), TransportError> {
        let sample = self.publisher.loan_uninit().map_err(TransportError::ShmLoan)?;
        sample.write_payload(msg).send().map_err(TransportError::ShmSend)?;
        self.link.stats.sent += 1;
        Ok(())
    }

    fn newest(&mut self) -> Result<Option<Rx>, TransportError> {
        let mut newest = None;
        while let Some(sample) = self.subscriber.receive().map_err(TransportError::ShmReceive)? {
            if newest.is_some() {
                self.link.stats.superseded += 1;
            }
            newest = Some(*sample);
        }
        Ok(newest)
    }
}

/// The controller's end over shared memory.
pub struct ShmController {
    ends: Ends<RobotInMsg, RobotOutMsg>,
    limits: OutLimits,
}

impl ShmController {
    /// Opens (or creates) both services of `settings`.
    pub fn new(settings: &ShmSettings) -> Result<Self, SetupError> {
        let ends = Ends::new(&settings.robot_in_name(), &settings.robot_out_name())?;
        Ok(Self { ends, limits: OutLimits::default() })
    }
    /// Replaces the value checks applied to received robot-out.
    pub fn set_limits(&mut self, limits: OutLimits) {
        self.limits = limits;
    }
}

impl ControllerTransport for ShmController {
    fn send_user_in(&mut self, u: &CassieUserIn) -> Result<(), TransportError> {
        let h = self.ends.link.next_out();
        self.send_user_in_with_header(u, h)
    }
    fn send_user_in_with_header(&mut self, u: &CassieUserIn, h: PacketHeader) -> Result<(), TransportError> {
        self.ends.send(RobotInMsg { header: h, user_in: *u })
    }
    fn recv_out(&mut self) -> Result<Option<Received<CassieOut>>, TransportError> {
        match self.ends.newest()? {
            None => Ok(None),
            Some(m) => self.ends.link.accept(m.header, validate_out(&m.out, &self.limits).map(|()| m.out)),
        }
    }
    fn stats(&self) -> LinkStats {
        self.ends.link.stats
    }
}

/// The robot's (or a simulator's) end over shared memory.
pub struct ShmRobot {
    ends: Ends<RobotOutMsg, RobotInMsg>,
}

impl ShmRobot {
    /// Opens (or creates) both services of `settings`.
    pub fn new(settings: &ShmSettings) -> Result<Self, SetupError> {
        Ok(Self { ends: Ends::new(&settings.robot_out_name(), &settings.robot_in_name())? })
    }
}

impl RobotTransport for ShmRobot {
    fn send_out(&mut self, o: &CassieOut) -> Result<(), TransportError> {
        let h = self.ends.link.next_out();
        self.send_out_with_header(o, h)
    }
    fn send_out_with_header(&mut self, o: &CassieOut, h: PacketHeader) -> Result<(), TransportError> {
        self.ends.send(RobotOutMsg { header: h, out: *o })
    }
    fn recv_user_in(&mut self) -> Result<Option<Received<CassieUserIn>>, TransportError> {
        match self.ends.newest()? {
            None => Ok(None),
            Some(m) => self.ends.link.accept(m.header, validate_user_in(&m.user_in).map(|()| m.user_in)),
        }
    }
    fn stats(&self) -> LinkStats {
        self.ends.link.stats
    }
}
