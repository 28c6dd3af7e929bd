//! Transports: one pair of traits, three implementations.
//!
//! - [`ControllerTransport`]: the controller's end (receives `cassie_out_t`, sends
//!   `cassie_user_in_t`).
//! - [`RobotTransport`]: the mirror, for the robot, a simulator bridge or a test.
//! - [`command`]: the operator's command service ([`crate::CommandMsg`]), iceoryx2 or mock.
//! - [`status`]: the robot binary's status for operators ([`crate::StatusMsg`]), iceoryx2.
//!
//! Every implementation keeps only the **newest** message on receive (as Agility's
//! `get_newest_packet`), runs Agility's header arithmetic ([`HeaderState`]) on it, validates the
//! payload, and counts what it dropped in [`LinkStats`]. A repeated or stale sequence number is
//! returned with [`SeqStatus::Repeated`]/[`SeqStatus::Stale`] (and counted): the caller treats it
//! as bad data. An invalid payload is [`TransportError::Invalid`].

pub mod command;
pub mod mock;
pub mod shm;
pub mod status;
pub mod udp;

use crate::seq::{HeaderInfo, HeaderState, PacketHeader, SeqStatus};
use crate::types::{CassieOut, CassieUserIn};
use crate::validate::DecodeError;
use std::time::{Duration, Instant};

/// A received message with its header and sequence classification.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Received<T> {
    /// The validated payload.
    pub msg: T,
    /// The header as received.
    pub header: PacketHeader,
    /// Delay, diff and status from [`HeaderState::on_receive`].
    pub info: HeaderInfo,
}

/// Counters of one end of a link (since construction).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LinkStats {
    /// Messages sent.
    pub sent: u64,
    /// Messages accepted (header processed), valid or not.
    pub received: u64,
    /// Valid-looking messages discarded because a newer one was waiting.
    pub superseded: u64,
    /// UDP datagrams dropped because they came from another address.
    pub dropped_wrong_source: u64,
    /// UDP datagrams dropped because of their length.
    pub dropped_wrong_length: u64,
    /// Messages whose payload failed validation.
    pub invalid: u64,
    /// Messages with a repeated sequence number.
    pub repeated: u64,
    /// Messages with a sequence number older than the previous one.
    pub stale: u64,
    /// Sequence numbers skipped (sum over gaps).
    pub lost: u64,
}

/// Errors on the hot path (send/receive). `Copy`, no heap.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum TransportError {
    /// A socket call failed.
    #[error("socket error: {0:?}")]
    Io(std::io::ErrorKind),
    /// The payload failed validation (the header was still processed).
    #[error("invalid message ({info:?}): {error}")]
    Invalid {
        /// What was wrong.
        error: DecodeError,
        /// Its sequence information.
        info: HeaderInfo,
    },
    /// iceoryx2 could not loan a sample.
    #[error("shared memory loan failed: {0:?}")]
    ShmLoan(iceoryx2::port::LoanError),
    /// iceoryx2 could not send a sample.
    #[error("shared memory send failed: {0:?}")]
    ShmSend(iceoryx2::port::SendError),
    /// iceoryx2 could not receive a sample.
    #[error("shared memory receive failed: {0:?}")]
    ShmReceive(iceoryx2::port::ReceiveError),
    /// An operator command failed validation ([`crate::command::validate_command`]).
    #[error("invalid command (seq {seq}): {error}")]
    InvalidCommand {
        /// What was wrong.
        error: crate::command::CommandError,
        /// Its sequence number as received.
        seq: u64,
    },
}

/// Errors while setting a transport up (allocation allowed here).
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// Binding or configuring a socket failed.
    #[error("socket set-up failed: {0}")]
    Io(#[from] std::io::Error),
    /// Creating an iceoryx2 node, service or port failed.
    #[error("shared memory set-up failed at {op}: {detail}")]
    Shm {
        /// The step that failed.
        op: &'static str,
        /// iceoryx2's error, formatted.
        detail: String,
    },
}

/// Header state and counters shared by every implementation.
#[derive(Clone, Copy, Debug)]
pub struct Link {
    /// Sequence state.
    pub header: HeaderState,
    /// Counters.
    pub stats: LinkStats,
}

impl Default for Link {
    fn default() -> Self {
        Self { header: HeaderState::new(), stats: LinkStats::default() }
    }
}

impl Link {
    /// Processes the header of an accepted message and classifies its payload.
    pub fn accept<T>(&mut self, header: PacketHeader, payload: Result<T, DecodeError>) -> Result<Option<Received<T>>, TransportError> {
        let info = self.header.on_receive(header);
        let s = &mut self.stats;
        s.received += 1;
        match info.status {
            SeqStatus::Repeated => s.repeated += 1,
            SeqStatus::Stale => s.stale += 1,
            SeqStatus::Gap { lost } => s.lost += u64::from(lost),
            SeqStatus::First | SeqStatus::InOrder => {}
        }
        match payload {
            Ok(msg) => Ok(Some(Received { msg, header, info })),
            Err(error) => {
                s.invalid += 1;
                Err(TransportError::Invalid { error, info })
            }
        }
    }

    /// The header for the next send.
    pub fn next_out(&mut self) -> PacketHeader {
        self.header.next_out()
    }
}

/// Busy-polling window before [`poll_until`] starts yielding the CPU (a 2 kHz packet is due
/// within 500 µs; yielding on a loaded machine can cost a whole scheduler slice).
const SPIN: Duration = Duration::from_micros(200);

/// Polls `f` until it yields a message or `timeout` passes (spinning for [`SPIN`], then
/// yielding between polls).
fn poll_until<T>(timeout: Duration, mut f: impl FnMut() -> Result<Option<T>, TransportError>) -> Result<Option<T>, TransportError> {
    let start = Instant::now();
    loop {
        if let Some(m) = f()? {
            return Ok(Some(m));
        }
        let elapsed = start.elapsed();
        if elapsed >= timeout {
            return Ok(None);
        }
        if elapsed < SPIN {
            core::hint::spin_loop();
        } else {
            std::thread::yield_now();
        }
    }
}

/// The controller's end of a link.
pub trait ControllerTransport {
    /// Sends a command with the next header.
    fn send_user_in(&mut self, u: &CassieUserIn) -> Result<(), TransportError>;
    /// Sends a command with a given header (fault injection: repeated or stale numbers).
    fn send_user_in_with_header(&mut self, u: &CassieUserIn, h: PacketHeader) -> Result<(), TransportError>;
    /// The newest robot-out message, if any arrived since the last call. Never blocks.
    fn recv_out(&mut self) -> Result<Option<Received<CassieOut>>, TransportError>;
    /// Counters.
    fn stats(&self) -> LinkStats;
    /// [`ControllerTransport::recv_out`], polled until a message arrives or `timeout` passes.
    fn recv_out_timeout(&mut self, timeout: Duration) -> Result<Option<Received<CassieOut>>, TransportError> {
        poll_until(timeout, || self.recv_out())
    }
}

/// The robot's (or simulator's) end of a link.
pub trait RobotTransport {
    /// Sends robot-out with the next header.
    fn send_out(&mut self, o: &CassieOut) -> Result<(), TransportError>;
    /// Sends robot-out with a given header (fault injection: repeated or stale numbers).
    fn send_out_with_header(&mut self, o: &CassieOut, h: PacketHeader) -> Result<(), TransportError>;
    /// The newest command, if any arrived since the last call. Never blocks.
    fn recv_user_in(&mut self) -> Result<Option<Received<CassieUserIn>>, TransportError>;
    /// Counters.
    fn stats(&self) -> LinkStats;
    /// [`RobotTransport::recv_user_in`], polled until a message arrives or `timeout` passes.
    fn recv_user_in_timeout(&mut self, timeout: Duration) -> Result<Option<Received<CassieUserIn>>, TransportError> {
        poll_until(timeout, || self.recv_user_in())
    }
}
