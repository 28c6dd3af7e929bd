//! One OSC update (objectives, projection, QP data update, solve) after set-up: count heap
//! allocations with a counting global allocator.
mod common;

use osc::OscSettings;

#[global_allocator]
static GLOBAL: alloc_counter::CountingAllocator = alloc_counter::CountingAllocator;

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
    alloc_counter::reset();
    alloc_counter::arm();
    let mut solved = 0;
    for i in 0..n {
        let (q, v) = &states[i % states.len()];
        let (mode, stance) = common::MODES[(i / 7) % 4];
        let out = osc.update(&cassie, &mut data, &common::input(q, v, &refs, mode, stance, 0.5, Some(i % 2)));
        solved += usize::from(out.status.is_usable());
    }
    alloc_counter::disarm();
    let (count, bytes) = (alloc_counter::count(), alloc_counter::bytes());
    eprintln!("{count} allocations ({bytes} bytes) in {n} OSC updates");
    assert_eq!(solved, n);
    // Our code allocates nothing. Clarabel 0.11.1's solve() allocates exactly one block per call:
    // its timers clear the "solve" timer's sub-timer map and rebuild a nested HashMap
    // (src/timers/timers.rs; there is no feature to turn the timers off). Pin that figure, so any
    // new allocation on our side fails this test.
    assert_eq!(count, n, "{count} allocations in {n} updates");
}
