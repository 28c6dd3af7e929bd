//! A non-blocking MCAP logger (work in progress).
