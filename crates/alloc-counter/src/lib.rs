//! A counting global allocator for tests that prove a hot path never allocates.
//!
//! ```ignore
//! #[global_allocator]
//! static GLOBAL: alloc_counter::CountingAllocator = alloc_counter::CountingAllocator;
//!
//! alloc_counter::reset();
//! alloc_counter::arm();
//! hot_path();
//! alloc_counter::disarm();
//! assert_eq!(alloc_counter::count(), 0);
//! ```
//! Counting is per thread: only allocations made by a thread that called [`arm`] are counted, so
//! the test harness's own threads (and, say, a logger thread) do not disturb the figure.
#![allow(unsafe_code)] // implementing GlobalAlloc is unsafe by definition
#![warn(missing_docs)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

thread_local! {
    // Const-initialised and without a destructor: reading it never allocates.
    static ARMED: Cell<bool> = const { Cell::new(false) };
}
static COUNT: AtomicUsize = AtomicUsize::new(0);
static BYTES: AtomicUsize = AtomicUsize::new(0);
static FREES: AtomicUsize = AtomicUsize::new(0);

/// The system allocator, counting allocations and reallocations while armed.
pub struct CountingAllocator;

// SAFETY: every call forwards to the system allocator with the caller's arguments; counting
// touches only atomics and never allocates.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        record(layout.size());
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        record(layout.size());
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        if ARMED.try_with(Cell::get).unwrap_or(false) {
            FREES.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        record(new_size);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[inline]
fn record(size: usize) {
    if ARMED.try_with(Cell::get).unwrap_or(false) {
        COUNT.fetch_add(1, Ordering::Relaxed);
        BYTES.fetch_add(size, Ordering::Relaxed);
    }
}

/// Starts counting this thread's allocations.
pub fn arm() {
    ARMED.with(|a| a.set(true));
}
/// Stops counting this thread's allocations.
pub fn disarm() {
    ARMED.with(|a| a.set(false));
}
/// Allocations counted since the last reset.
pub fn count() -> usize {
    COUNT.load(Ordering::SeqCst)
}
/// Bytes requested by the counted allocations.
pub fn bytes() -> usize {
    BYTES.load(Ordering::SeqCst)
}
/// Frees counted since the last reset (not part of [`count`]: a free is not an allocation, but a
/// loop that must not call the allocator at all checks both).
pub fn frees() -> usize {
    FREES.load(Ordering::SeqCst)
}
/// Zeroes the counters.
pub fn reset() {
    COUNT.store(0, Ordering::SeqCst);
    BYTES.store(0, Ordering::SeqCst);
    FREES.store(0, Ordering::SeqCst);
}
/// Returns the count and zeroes the counters.
pub fn take() -> usize {
    BYTES.store(0, Ordering::SeqCst);
    COUNT.swap(0, Ordering::SeqCst)
}
