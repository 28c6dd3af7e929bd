//! Real-time memory: the control thread allocates from a preallocated TLSF pool, never from the
//! system allocator, and the process is locked in RAM with its stack pre-faulted.
//!
//! **Why a pool, not "no allocation".** Two allocations are left in the steady-state loop, both
//! inside dependencies with no switch to avoid them: Clarabel 0.11.1 (the newest release) rebuilds
//! a timer map on every `solve()` (404 B), and iceoryx2 0.10 allocates 48 B per send. The other
//! option of the issue, a solver path that never calls Clarabel in steady state, would mean a
//! second QP solver inside `osc` (another team's crate) verified against Clarabel: more code on
//! the safety path than the problem is worth. A TLSF pool (the `rlsf` crate: O(1) allocate and
//! free, bounded fragmentation) keeps both allocations and takes the system allocator (its
//! locks, `brk`/`mmap`, page faults) off the loop:
//!
//! * [`RtAllocator`] is the binary's `#[global_allocator]`. A thread that called [`enter`]
//!   allocates from the pool; every other thread, and a pool that is full, from the inner
//!   allocator (the system's). A free goes wherever its block came from (by address), whichever
//!   thread frees it.
//! * The pool is one block of [`init_pool`]'s size, taken once at start-up, written to (every
//!   page faulted in) and locked with the rest of the process by [`lock_memory`]
//!   (`mlockall(MCL_CURRENT | MCL_FUTURE)`); [`prefault_stack`] touches the loop's stack.
//! * [`stats`] counts pool allocations, bytes in use, the peak, and fallbacks to the system
//!   allocator (a full pool; 0 is the expected value). `bins/tests/alloc.rs` wraps the inner
//!   allocator in the counting allocator and asserts that the loop makes 0 system-allocator calls
//!   (0 bytes) on every path.
//!
//! The `unsafe` here is what a global allocator and `mlockall` need; each item carries its own
//! `allow` and `SAFETY` note.

use core::alloc::{GlobalAlloc, Layout};
use core::mem::MaybeUninit;
use core::ptr::NonNull;
use std::cell::{Cell, UnsafeCell};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};

type Tlsf = rlsf::Tlsf<'static, u32, u32, 24, 8>;

/// The pool behind a spin lock (held for one O(1) TLSF operation; no allocation inside).
struct Pool {
    lock: AtomicBool,
    tlsf: UnsafeCell<Tlsf>,
}

// SAFETY: `tlsf` is only reached through `with`, which holds `lock` (mutual exclusion), and the
// TLSF's pointers point into the pool block, which lives for the whole process.
#[allow(unsafe_code)]
unsafe impl Sync for Pool {}

static POOL: Pool = Pool { lock: AtomicBool::new(false), tlsf: UnsafeCell::new(Tlsf::new()) };
static START: AtomicUsize = AtomicUsize::new(0);
static END: AtomicUsize = AtomicUsize::new(0);
static ALLOCS: AtomicU64 = AtomicU64::new(0);
static ALLOC_BYTES: AtomicU64 = AtomicU64::new(0);
static IN_USE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);
static FALLBACKS: AtomicU64 = AtomicU64::new(0);
static LOCKED: AtomicBool = AtomicBool::new(false);

thread_local! {
    // Const-initialised, no destructor: reading it never allocates.
    static RT: Cell<bool> = const { Cell::new(false) };
}

impl Pool {
    fn with<R>(&self, f: impl FnOnce(&mut Tlsf) -> R) -> R {
        let mut spins = 0u32;
        while self.lock.compare_exchange_weak(false, true, Ordering::Acquire, Ordering::Relaxed).is_err() {
            spins += 1;
            if spins > 1000 {
                std::thread::yield_now();
            } else {
                core::hint::spin_loop();
            }
        }
        // SAFETY: the lock is held: no other reference to the TLSF exists.
        #[allow(unsafe_code)]
        let r = f(unsafe { &mut *self.tlsf.get() });
        self.lock.store(false, Ordering::Release);
        r
    }
}

fn in_pool(ptr: *mut u8) -> bool {
    let p = ptr as usize;
    p >= START.load(Ordering::Relaxed) && p < END.load(Ordering::Relaxed)
}

fn rt_thread() -> bool {
    RT.try_with(Cell::get).unwrap_or(false)
}

/// The binary's global allocator: the pool for threads that called [`enter`], `A` otherwise.
pub struct RtAllocator<A> {
    inner: A,
}

impl<A> RtAllocator<A> {
    /// Wraps the allocator used by every other thread (and when the pool is full).
    pub const fn new(inner: A) -> Self {
        Self { inner }
    }
}

fn pool_alloc(layout: Layout) -> Option<*mut u8> {
    let p = POOL.with(|t| t.allocate(layout))?;
    ALLOCS.fetch_add(1, Ordering::Relaxed);
    ALLOC_BYTES.fetch_add(layout.size() as u64, Ordering::Relaxed);
    let now = IN_USE.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
    PEAK.fetch_max(now, Ordering::Relaxed);
    Some(p.as_ptr())
}

// SAFETY: blocks from the pool are returned to the pool (by address range) with their alignment,
// others to `inner` with the caller's layout; sizes and alignments come from `layout` unchanged,
// and a realloc across the two copies `min(old, new)` bytes before freeing the old block.
#[allow(unsafe_code)]
unsafe impl<A: GlobalAlloc> GlobalAlloc for RtAllocator<A> {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if rt_thread() {
            if let Some(p) = pool_alloc(layout) {
                return p;
            }
            FALLBACKS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: the caller's contract.
        unsafe { self.inner.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if rt_thread() {
            if let Some(p) = pool_alloc(layout) {
                // SAFETY: `p` is a fresh block of `layout.size()` bytes.
                unsafe { p.write_bytes(0, layout.size()) };
                return p;
            }
            FALLBACKS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: the caller's contract.
        unsafe { self.inner.alloc_zeroed(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        if in_pool(ptr) {
            IN_USE.fetch_sub(layout.size(), Ordering::Relaxed);
            // SAFETY: `ptr` was allocated by this pool (it lies inside it) with `layout.align()`.
            POOL.with(|t| unsafe { t.deallocate(NonNull::new_unchecked(ptr), layout.align()) });
        } else {
            // SAFETY: the caller's contract; the block came from `inner`.
            unsafe { self.inner.dealloc(ptr, layout) }
        }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if !in_pool(ptr) && !rt_thread() {
            // SAFETY: the caller's contract; the block came from `inner`.
            return unsafe { self.inner.realloc(ptr, layout, new_size) };
        }
        // SAFETY: the caller guarantees `new_size` rounded to `layout.align()` does not overflow.
        let new_layout = unsafe { Layout::from_size_align_unchecked(new_size, layout.align()) };
        // SAFETY: `new_layout` has a non-zero size (the caller's contract).
        let new = unsafe { self.alloc(new_layout) };
        if !new.is_null() {
            // SAFETY: both blocks are valid for `min(old, new)` bytes and do not overlap.
            unsafe {
                core::ptr::copy_nonoverlapping(ptr, new, layout.size().min(new_size));
                self.dealloc(ptr, layout);
            }
        }
        new
    }
}

/// Takes `bytes` from the system once, faults every page in, and makes it the pool. Later calls
/// do nothing and return the size of the first pool.
pub fn init_pool(bytes: usize) -> usize {
    if END.load(Ordering::SeqCst) != 0 {
        return END.load(Ordering::SeqCst) - START.load(Ordering::SeqCst);
    }
    // Written (faulted in) by the zeroed allocation's memset; the pool lives until exit.
    let block: &'static mut [MaybeUninit<u8>] = Box::leak(vec![MaybeUninit::new(0u8); bytes].into_boxed_slice());
    for page in block.chunks_mut(4096) {
        page[0] = MaybeUninit::new(1);
    }
    let (start, len) = (block.as_ptr() as usize, block.len());
    POOL.with(|t| {
        // The returned token only says the block is borrowed for 'static: it is.
        let _ = t.insert_free_block(block);
    });
    START.store(start, Ordering::SeqCst);
    END.store(start + len, Ordering::SeqCst);
    len
}

/// From now on, this thread's allocations come from the pool (call [`init_pool`] first).
pub fn enter() {
    RT.with(|r| r.set(true));
}

/// This thread allocates from the system again.
pub fn leave() {
    RT.with(|r| r.set(false));
}

/// `mlockall(MCL_CURRENT | MCL_FUTURE)`: every page of the process, now and later, stays in RAM.
/// Fails without `CAP_IPC_LOCK` when the memory exceeds `RLIMIT_MEMLOCK`.
pub fn lock_memory() -> Result<(), String> {
    // SAFETY: mlockall takes flags only and touches no Rust-visible memory.
    #[allow(unsafe_code)]
    let r = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
    if r == 0 {
        LOCKED.store(true, Ordering::SeqCst);
        Ok(())
    } else {
        Err(format!("mlockall: {}", std::io::Error::last_os_error()))
    }
}

/// Stack pre-faulted by [`prefault_stack`] (bytes).
pub const PREFAULT_STACK: usize = 512 * 1024;

/// Touches [`PREFAULT_STACK`] bytes of this thread's stack so that the loop never faults a stack
/// page in (with [`lock_memory`] they then stay resident).
#[inline(never)]
pub fn prefault_stack() {
    let mut buf = [0u8; PREFAULT_STACK];
    for page in buf.chunks_mut(4096) {
        page[0] = 1;
    }
    std::hint::black_box(&mut buf);
}

/// What the pool did (since start).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PoolStats {
    /// Pool size (bytes; 0 before [`init_pool`]).
    pub size: usize,
    /// Allocations served by the pool.
    pub allocs: u64,
    /// Bytes requested by them.
    pub alloc_bytes: u64,
    /// Bytes in use now.
    pub in_use: usize,
    /// Most bytes in use at once.
    pub peak: usize,
    /// Allocations of a pool thread that went to the system allocator (the pool was full).
    pub fallbacks: u64,
    /// [`lock_memory`] succeeded.
    pub locked: bool,
}

/// The pool's counters.
pub fn stats() -> PoolStats {
    PoolStats {
        size: END.load(Ordering::Relaxed) - START.load(Ordering::Relaxed),
        allocs: ALLOCS.load(Ordering::Relaxed),
        alloc_bytes: ALLOC_BYTES.load(Ordering::Relaxed),
        in_use: IN_USE.load(Ordering::Relaxed),
        peak: PEAK.load(Ordering::Relaxed),
        fallbacks: FALLBACKS.load(Ordering::Relaxed),
        locked: LOCKED.load(Ordering::Relaxed),
    }
}

impl PoolStats {
    /// As one JSON object (allocates: for the exit summary).
    pub fn to_json(&self) -> String {
        format!(
            "{{\"pool_bytes\":{},\"pool_allocs\":{},\"pool_alloc_bytes\":{},\"pool_in_use\":{},\"pool_peak\":{},\"pool_fallbacks\":{},\"mlockall\":{}}}",
            self.size, self.allocs, self.alloc_bytes, self.in_use, self.peak, self.fallbacks, self.locked
        )
    }
}
