//! A panic is a damping event, not the end of the process.
//!
//! * The release profile keeps `panic = "unwind"` (workspace `Cargo.toml`), so a panic can be
//!   caught: [`crate::run::run`] runs each loop iteration (receive, tick, send) inside
//!   `catch_unwind`. A caught panic ends the loop with `ended_by = "panic"`; the shutdown that
//!   follows does not trust the robot stack any more: it answers each packet with damping computed
//!   from that packet's own motor velocities, then sends zero torque, then the log is flushed, and
//!   `main` exits with [`PANIC_EXIT_CODE`].
//! * A panic on another thread (the status publisher, the MCAP writer) cannot be caught by the
//!   loop, so [`install`] adds a panic hook that raises a process-wide flag (and then runs the
//!   previous hook, which prints the message); the loop checks the flag every iteration (one
//!   relaxed atomic load) and ends the same way.
//!
//! The test-only hook is the **test's own code**: a `CommandReceiver` that panics inside
//! `Robot::on_packet`, a status sink that panics on the publisher thread, a log record whose
//! serialisation panics on the writer thread (`bins/tests/panic.rs`). No code path of the
//! shipped binary, no feature and no environment variable can trigger a panic on purpose.

use std::sync::Once;
use std::sync::atomic::{AtomicBool, Ordering};

/// `cassie-control`'s exit code after a panic (1 is a start-up error, 0 a normal end).
pub const PANIC_EXIT_CODE: u8 = 3;

static RAISED: AtomicBool = AtomicBool::new(false);
static INSTALL: Once = Once::new();

/// Installs the panic hook (once per process; later calls do nothing).
pub fn install() {
    INSTALL.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            RAISED.store(true, Ordering::SeqCst);
            previous(info);
        }));
    });
}

/// Some thread of the process panicked since start (or the last [`clear`]).
pub fn raised() -> bool {
    RAISED.load(Ordering::Relaxed)
}

/// Clears the flag (tests that inject panics one after another).
pub fn clear() {
    RAISED.store(false, Ordering::SeqCst);
}
