//! In-process mock: two ends sharing newest-only slots behind a mutex. Messages are passed as
//! structs (no wire encoding) and validated on receive, like the shared-memory transport.

use super::{ControllerTransport, Link, LinkStats, Received, RobotTransport, TransportError};
use crate::seq::PacketHeader;
use crate::types::{CassieOut, CassieUserIn};
use crate::validate::{OutLimits, validate_out, validate_user_in};
use std::sync::{Arc, Mutex, MutexGuard};

#[derive(Default)]
struct Slots {
    out: Option<(PacketHeader, CassieOut)>,
    out_superseded: u64,
    user_in: Option<(PacketHeader, CassieUserIn)>,
    in_superseded: u64,
}

type Shared = Arc<Mutex<Slots>>;

fn lock(s: &Shared) -> MutexGuard<'_, Slots> {
    s.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// The controller's end of a mock link.
pub struct MockController {
    shared: Shared,
    link: Link,
    limits: OutLimits,
}

/// The robot's end of a mock link.
pub struct MockRobot {
    shared: Shared,
    link: Link,
}

/// A connected pair of mock ends.
pub fn pair() -> (MockController, MockRobot) {
    let shared: Shared = Arc::default();
    (
        MockController { shared: shared.clone(), link: Link::default(), limits: OutLimits::default() },
        MockRobot { shared, link: Link::default() },
    )
}

impl MockController {
    /// Replaces the value checks applied to received robot-out.
    pub fn set_limits(&mut self, limits: OutLimits) {
        self.limits = limits;
    }
}

impl ControllerTransport for MockController {
    fn send_user_in(&mut self, u: &CassieUserIn) -> Result<(), TransportError> {
        let h = self.link.next_out();
        self.send_user_in_with_header(u, h)
    }
    fn send_user_in_with_header(&mut self, u: &CassieUserIn, h: PacketHeader) -> Result<(), TransportError> {
        self.link.stats.sent += 1;
        let mut s = lock(&self.shared);
        if s.user_in.replace((h, *u)).is_some() {
            s.in_superseded += 1;
        }
        Ok(())
    }
    fn recv_out(&mut self) -> Result<Option<Received<CassieOut>>, TransportError> {
        let (taken, superseded) = {
            let mut s = lock(&self.shared);
            (s.out.take(), core::mem::take(&mut s.out_superseded))
        };
        self.link.stats.superseded += superseded;
        match taken {
            None => Ok(None),
            Some((h, o)) => self.link.accept(h, validate_out(&o, &self.limits).map(|()| o)),
        }
    }
    fn stats(&self) -> LinkStats {
        self.link.stats
    }
}

impl RobotTransport for MockRobot {
    fn send_out(&mut self, o: &CassieOut) -> Result<(), TransportError> {
        let h = self.link.next_out();
        self.send_out_with_header(o, h)
    }
    fn send_out_with_header(&mut self, o: &CassieOut, h: PacketHeader) -> Result<(), TransportError> {
        self.link.stats.sent += 1;
        let mut s = lock(&self.shared);
        if s.out.replace((h, *o)).is_some() {
            s.out_superseded += 1;
        }
        Ok(())
    }
    fn recv_user_in(&mut self) -> Result<Option<Received<CassieUserIn>>, TransportError> {
        let (taken, superseded) = {
            let mut s = lock(&self.shared);
            (s.user_in.take(), core::mem::take(&mut s.in_superseded))
        };
        self.link.stats.superseded += superseded;
        match taken {
            None => Ok(None),
            Some((h, u)) => self.link.accept(h, validate_user_in(&u).map(|()| u)),
        }
    }
    fn stats(&self) -> LinkStats {
        self.link.stats
    }
}
