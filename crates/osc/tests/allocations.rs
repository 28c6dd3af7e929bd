//! One OSC update (objectives, projection, QP data update, solve) after set-up: count heap
//! allocations with a counting global allocator.
#![allow(unsafe_code)] // a global allocator is unsafe by definition
mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use osc::OscSettings;

struct Counting;
static ARMED: AtomicBool = AtomicBool::new(false);
static COUNT: AtomicUsize = AtomicUsize::new(0);
static BYTES: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if ARMED.load(Ordering::Relaxed) {
            COUNT.fetch_add(1, Ordering::Relaxed);
            BYTES.fetch_add(l.size(), Ordering::Relaxed);
        }
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        if ARMED.load(Ordering::Relaxed) {
            COUNT.fetch_add(1, Ordering::Relaxed);
            BYTES.fetch_add(n, Ordering::Relaxed);
        }
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn osc_update_allocations_are_counted() {
    let cassie = common::cassie();
    let mut osc = common::osc(&cassie, OscSettings::default());
    let mut data = common::data(&cassie);
    let mut rng = common::rng(60);
    let states: Vec<_> = (0..8).map(|_| common::random_state(&cassie, &mut rng)).collect();
    let refs = common::references(&mut rng);
    // Warm every mode's solver once.
    for (mode, stance) in common::MODES {
        osc.update(&cassie, &mut data, &common::input(&states[0].0, &states[0].1, &refs, mode, stance, 0.5, Some(0)));
    }
    let n = 1000;
    COUNT.store(0, Ordering::SeqCst);
    BYTES.store(0, Ordering::SeqCst);
    ARMED.store(true, Ordering::SeqCst);
    let mut solved = 0;
    for i in 0..n {
        let (q, v) = &states[i % states.len()];
        let (mode, stance) = common::MODES[(i / 7) % 4];
        let out = osc.update(&cassie, &mut data, &common::input(q, v, &refs, mode, stance, 0.5, Some(i % 2)));
        solved += usize::from(out.status.is_usable());
    }
    ARMED.store(false, Ordering::SeqCst);
    let (count, bytes) = (COUNT.load(Ordering::SeqCst), BYTES.load(Ordering::SeqCst));
    eprintln!("{count} allocations ({bytes} bytes) in {n} OSC updates");
    assert_eq!(solved, n);
    // Our code allocates nothing. Clarabel 0.11.1's solve() allocates exactly one block per call:
    // its timers clear the "solve" timer's sub-timer map and rebuild a nested HashMap
    // (src/timers/timers.rs; there is no feature to turn the timers off). Pin that figure, so any
    // new allocation on our side fails this test.
    assert_eq!(count, n, "{count} allocations in {n} updates");
}
