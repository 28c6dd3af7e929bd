//! One OSC update (objectives, projection, QP data update, solve) after set-up: count heap
//! allocations with a counting global allocator.
#![allow(clippy::unwrap_used, clippy::expect_used)]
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
    // Warm every mode's solver once (a state whose unconstrained optimum is feasible skips it).
    for (mode, stance) in common::MODES {
        for (q, v) in &states {
            osc.update(&cassie, &mut data, &common::input(q, v, &refs, mode, stance, 0.5, Some(0)));
            if osc.solve_path(stance).solver_calls() > 0 {
                break;
            }
        }
    }
    let n = 1000;
    alloc_counter::reset();
    alloc_counter::arm();
    let (mut solved, mut solver_calls) = (0, 0);
    for i in 0..n {
        let (q, v) = &states[i % states.len()];
        let (mode, stance) = common::MODES[(i / 7) % 4];
        let out = osc.update(&cassie, &mut data, &common::input(q, v, &refs, mode, stance, 0.5, Some(i % 2)));
        solved += usize::from(out.status.is_usable());
        solver_calls += osc.solve_path(stance).solver_calls() as usize;
    }
    alloc_counter::disarm();
    let (count, bytes) = (alloc_counter::count(), alloc_counter::bytes());
    eprintln!("{count} allocations ({bytes} bytes) in {n} OSC updates, {solver_calls} solver calls");
    assert_eq!(solved, n);
    // Both kinds occur in this set: the unconstrained optimum returned directly, and Clarabel.
    assert!(solver_calls > 0 && solver_calls < n, "{solver_calls} solver calls in {n} updates");
    // Our code allocates nothing. Clarabel 0.11.1's solve() allocates exactly one block per call:
    // its timers clear the "solve" timer's sub-timer map and rebuild a nested HashMap
    // (src/timers/timers.rs; there is no feature to turn the timers off). Pin that figure, so any
    // new allocation on our side fails this test.
    assert_eq!(count, solver_calls, "{count} allocations in {n} updates with {solver_calls} solver calls");
}
