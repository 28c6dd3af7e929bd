//! Agility's 2-byte packet header and its sequence arithmetic (spec §2.4, OSU `udp.c`
//! `process_packet_header`). Byte 0 is the sender's own sequence number, byte 1 echoes byte 0 of
//! the peer's latest packet. All arithmetic is 8-bit and wraps; differences are read as `i8`.

use iceoryx2::prelude::ZeroCopySend;

/// Header length on the wire (bytes).
pub const HEADER_LEN: usize = 2;

/// The packet header.
#[repr(C)]
// The ZeroCopySend derive is an `unsafe impl` of a marker trait: sound for this `#[repr(C)]`
// type of integers and floats only (no bool, no enum, no pointers, no heap).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ZeroCopySend)]
pub struct PacketHeader {
    /// The sender's sequence number (byte 0).
    pub seq: u8,
    /// Echo of the peer's latest `seq` (byte 1).
    pub ack: u8,
}

impl PacketHeader {
    /// As wire bytes.
    pub fn to_bytes(self) -> [u8; HEADER_LEN] {
        [self.seq, self.ack]
    }
    /// From wire bytes.
    pub fn from_bytes(b: [u8; HEADER_LEN]) -> Self {
        Self { seq: b[0], ack: b[1] }
    }
}

/// Classification of a received sequence number against the previous one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SeqStatus {
    /// The first packet since construction: nothing to compare with.
    First,
    /// Exactly one more than the previous packet.
    InOrder,
    /// Newer, with `lost` packets skipped.
    Gap {
        /// Number of sequence numbers skipped (1..=126).
        lost: u8,
    },
    /// The same sequence number as the previous packet: treat as bad data.
    Repeated,
    /// Older than the previous packet (diff < 0 as i8): treat as bad data.
    Stale,
}

impl SeqStatus {
    /// True for [`SeqStatus::Repeated`] and [`SeqStatus::Stale`].
    pub fn is_bad(self) -> bool {
        matches!(self, Self::Repeated | Self::Stale)
    }
}

/// What [`HeaderState::on_receive`] learned from a packet.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct HeaderInfo {
    /// Round trip in packets: our sequence number minus the peer's echo of it (i8).
    pub delay: i8,
    /// Peer's sequence number minus the previous one (i8; 1 = nothing lost).
    pub diff: i8,
    /// Classification of `diff`.
    pub status: SeqStatus,
}

/// Sequence state of one end of a link.
#[derive(Clone, Copy, Debug, Default)]
pub struct HeaderState {
    seq_out: u8,
    last_in: u8,
    started: bool,
    /// Whether the header built at the last receive has already been sent.
    answered: bool,
    out: PacketHeader,
}

impl HeaderState {
    /// A zeroed state (sequence numbers 0, nothing received).
    pub fn new() -> Self {
        Self { answered: true, ..Self::default() }
    }

    /// Agility's `process_packet_header`: `seq_out += 1`, `delay = seq_out − in.ack`,
    /// `diff = in.seq − last_in`, `last_in = in.seq`; the reply header becomes
    /// `[seq_out, in.seq]`.
    pub fn on_receive(&mut self, h: PacketHeader) -> HeaderInfo {
        self.seq_out = self.seq_out.wrapping_add(1);
        let delay = self.seq_out.wrapping_sub(h.ack) as i8;
        let diff = h.seq.wrapping_sub(self.last_in) as i8;
        self.last_in = h.seq;
        self.out = PacketHeader { seq: self.seq_out, ack: h.seq };
        self.answered = false;
        let status = if !self.started {
            SeqStatus::First
        } else {
            match diff {
                1 => SeqStatus::InOrder,
                0 => SeqStatus::Repeated,
                d if d < 0 => SeqStatus::Stale,
                d => SeqStatus::Gap { lost: (d - 1) as u8 },
            }
        };
        self.started = true;
        HeaderInfo { delay, diff, status }
    }

    /// The header for the next outgoing packet: the one built by the last receive (exactly
    /// Agility's behaviour when each received packet is answered once); a further send without a
    /// new receive advances our own sequence number again, so the peer never sees a repeat.
    pub fn next_out(&mut self) -> PacketHeader {
        if self.answered {
            self.seq_out = self.seq_out.wrapping_add(1);
            self.out.seq = self.seq_out;
        }
        self.answered = true;
        self.out
    }
}
