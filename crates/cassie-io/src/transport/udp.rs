//! UDP in Agility's protocol (spec §2.4, §3): each datagram is the 2-byte header followed by the
//! packed payload; 699 B robot → controller, 60 B controller → robot.
//!
//! Each end binds a local address and talks to one configured peer. On receive it drains the
//! (non-blocking) socket, **accepts only datagrams whose source is exactly the peer address and
//! whose length is exactly the expected one**, drops and counts the rest
//! ([`LinkStats::dropped_wrong_source`], [`LinkStats::dropped_wrong_length`]), and keeps the
//! newest accepted one (`get_newest_packet`). Send and receive use fixed buffers: no heap.

use super::{ControllerTransport, Link, LinkStats, Received, RobotTransport, SetupError, TransportError};
use crate::seq::{HEADER_LEN, PacketHeader};
use crate::types::{CassieOut, CassieUserIn};
use crate::validate::OutLimits;
use crate::wire::{CASSIE_OUT_PACKED_LEN, CASSIE_USER_IN_PACKED_LEN};
use std::io::ErrorKind;
use std::net::{Ipv4Addr, SocketAddr, SocketAddrV4, UdpSocket};

/// Robot → controller datagram length (bytes): header + `cassie_out_t`.
pub const OUT_DATAGRAM_LEN: usize = HEADER_LEN + CASSIE_OUT_PACKED_LEN;
/// Controller → robot datagram length (bytes): header + `cassie_user_in_t`.
pub const USER_IN_DATAGRAM_LEN: usize = HEADER_LEN + CASSIE_USER_IN_PACKED_LEN;
/// Receive buffer: larger than any expected datagram so longer ones are seen as too long.
const RX_BUF: usize = 2048;

/// Agility's robot (target PC) address: 10.10.10.3:25000.
pub const ROBOT_ADDR: SocketAddr = SocketAddr::V4(SocketAddrV4::new(Ipv4Addr::new(10, 10, 10, 3), 25000));
/// The user PC's address: 10.10.10.100:25001.
pub const USER_PC_ADDR: SocketAddr = SocketAddr::V4(SocketAddrV4::new(Ipv4Addr::new(10, 10, 10, 100), 25001));

/// Addresses of one end. Plain data.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UdpSettings {
    /// Address to bind. Controller default [`USER_PC_ADDR`]; robot default [`ROBOT_ADDR`].
    pub local: SocketAddr,
    /// The peer: destination of every send and, unless `source` is set, the only accepted
    /// source. Controller default [`ROBOT_ADDR`]; robot default [`USER_PC_ADDR`].
    pub peer: SocketAddr,
    /// The only accepted source address, if it differs from `peer` (default `None` = `peer`).
    /// The spec does not say from which port the robot sends; set this if it is not 25000.
    pub source: Option<SocketAddr>,
}

impl UdpSettings {
    /// The controller's defaults: bind 10.10.10.100:25001, talk to 10.10.10.3:25000.
    pub fn controller_default() -> Self {
        Self { local: USER_PC_ADDR, peer: ROBOT_ADDR, source: None }
    }
    /// The robot's defaults: bind 10.10.10.3:25000, talk to 10.10.10.100:25001.
    pub fn robot_default() -> Self {
        Self { local: ROBOT_ADDR, peer: USER_PC_ADDR, source: None }
    }
}

/// Socket, peer and buffers shared by both ends.
struct Endpoint {
    sock: UdpSocket,
    peer: SocketAddr,
    source: SocketAddr,
    link: Link,
    rx: [u8; RX_BUF],
}

impl Endpoint {
    fn new(sock: UdpSocket, peer: SocketAddr) -> Result<Self, SetupError> {
        sock.set_nonblocking(true)?;
        Ok(Self { sock, peer, source: peer, link: Link::default(), rx: [0; RX_BUF] })
    }

    fn send(&mut self, datagram: &[u8]) -> Result<(), TransportError> {
        self.sock.send_to(datagram, self.peer).map_err(|e| TransportError::Io(e.kind()))?;
        self.link.stats.sent += 1;
        Ok(())
    }

    /// Drains the socket; copies the newest acceptable datagram into `newest`.
    fn drain<const N: usize>(&mut self, newest: &mut [u8; N]) -> Result<bool, TransportError> {
        let mut got = false;
        loop {
            match self.sock.recv_from(&mut self.rx) {
                Ok((n, src)) => {
                    if src != self.source {
                        self.link.stats.dropped_wrong_source += 1;
                    } else if n != N {
                        self.link.stats.dropped_wrong_length += 1;
                    } else if let Some(d) = self.rx.get(..N) {
                        if got {
                            self.link.stats.superseded += 1;
                        }
                        newest.copy_from_slice(d);
                        got = true;
                    }
                }
                Err(e) if e.kind() == ErrorKind::WouldBlock => return Ok(got),
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) => return Err(TransportError::Io(e.kind())),
            }
        }
    }
}

fn split<const N: usize>(d: &[u8; N]) -> (PacketHeader, &[u8]) {
    (PacketHeader::from_bytes([d[0], d[1]]), &d[HEADER_LEN..])
}

/// The controller's end over UDP.
pub struct UdpController {
    ep: Endpoint,
    limits: OutLimits,
    newest: [u8; OUT_DATAGRAM_LEN],
}

impl UdpController {
    /// Binds `settings.local`.
    pub fn new(settings: &UdpSettings) -> Result<Self, SetupError> {
        let mut c = Self::from_socket(UdpSocket::bind(settings.local)?, settings.peer)?;
        c.set_accepted_source(settings.source.unwrap_or(settings.peer));
        Ok(c)
    }
    /// Uses an already bound socket (made non-blocking here); accepts datagrams from `peer` only.
    pub fn from_socket(sock: UdpSocket, peer: SocketAddr) -> Result<Self, SetupError> {
        Ok(Self { ep: Endpoint::new(sock, peer)?, limits: OutLimits::default(), newest: [0; OUT_DATAGRAM_LEN] })
    }
    /// Replaces the value checks applied to received robot-out.
    pub fn set_limits(&mut self, limits: OutLimits) {
        self.limits = limits;
    }
    /// The bound address.
    pub fn local_addr(&self) -> Result<SocketAddr, SetupError> {
        Ok(self.ep.sock.local_addr()?)
    }
    /// Accept datagrams only from `addr` (default: the peer).
    pub fn set_accepted_source(&mut self, addr: SocketAddr) {
        self.ep.source = addr;
    }
}

impl ControllerTransport for UdpController {
    fn send_user_in(&mut self, u: &CassieUserIn) -> Result<(), TransportError> {
        let h = self.ep.link.next_out();
        self.send_user_in_with_header(u, h)
    }
    fn send_user_in_with_header(&mut self, u: &CassieUserIn, h: PacketHeader) -> Result<(), TransportError> {
        let mut d = [0u8; USER_IN_DATAGRAM_LEN];
        d[..HEADER_LEN].copy_from_slice(&h.to_bytes());
        let mut payload = [0u8; CASSIE_USER_IN_PACKED_LEN];
        u.encode_to(&mut payload);
        d[HEADER_LEN..].copy_from_slice(&payload);
        self.ep.send(&d)
    }
    fn recv_out(&mut self) -> Result<Option<Received<CassieOut>>, TransportError> {
        if !self.ep.drain(&mut self.newest)? {
            return Ok(None);
        }
        let (h, payload) = split(&self.newest);
        let decoded = CassieOut::decode_with(payload, &self.limits);
        self.ep.link.accept(h, decoded)
    }
    fn stats(&self) -> LinkStats {
        self.ep.link.stats
    }
}

/// The robot's (or a simulator's) end over UDP.
pub struct UdpRobot {
    ep: Endpoint,
    newest: [u8; USER_IN_DATAGRAM_LEN],
}

impl UdpRobot {
    /// Binds `settings.local`.
    pub fn new(settings: &UdpSettings) -> Result<Self, SetupError> {
        let mut r = Self::from_socket(UdpSocket::bind(settings.local)?, settings.peer)?;
        r.set_accepted_source(settings.source.unwrap_or(settings.peer));
        Ok(r)
    }
    /// Uses an already bound socket (made non-blocking here); accepts datagrams from `peer` only.
    pub fn from_socket(sock: UdpSocket, peer: SocketAddr) -> Result<Self, SetupError> {
        Ok(Self { ep: Endpoint::new(sock, peer)?, newest: [0; USER_IN_DATAGRAM_LEN] })
    }
    /// The bound address.
    pub fn local_addr(&self) -> Result<SocketAddr, SetupError> {
        Ok(self.ep.sock.local_addr()?)
    }
    /// Accept datagrams only from `addr` (default: the peer).
    pub fn set_accepted_source(&mut self, addr: SocketAddr) {
        self.ep.source = addr;
    }
}

impl RobotTransport for UdpRobot {
    fn send_out(&mut self, o: &CassieOut) -> Result<(), TransportError> {
        let h = self.ep.link.next_out();
        self.send_out_with_header(o, h)
    }
    fn send_out_with_header(&mut self, o: &CassieOut, h: PacketHeader) -> Result<(), TransportError> {
        let mut d = [0u8; OUT_DATAGRAM_LEN];
        d[..HEADER_LEN].copy_from_slice(&h.to_bytes());
        let mut payload = [0u8; CASSIE_OUT_PACKED_LEN];
        o.encode_to(&mut payload);
        d[HEADER_LEN..].copy_from_slice(&payload);
        self.ep.send(&d)
    }
    fn recv_user_in(&mut self) -> Result<Option<Received<CassieUserIn>>, TransportError> {
        if !self.ep.drain(&mut self.newest)? {
            return Ok(None);
        }
        let (h, payload) = split(&self.newest);
        let decoded = CassieUserIn::decode(payload);
        self.ep.link.accept(h, decoded)
    }
    fn stats(&self) -> LinkStats {
        self.ep.link.stats
    }
}
