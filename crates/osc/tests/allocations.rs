//! One OSC update (objectives, projection, QP data update, solve) after set-up: count heap
//! allocations with a counting global allocator.
#![allow(clippy::unwrap_used, clippy::expect_used)]
mod common;

use osc::OscSettings;

#[global_allocator]
static GLOBAL: alloc_counter::CountingAllocator = alloc_counter::CountingAllocator;

/// The counter is global: one measurement at a time.
static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// The Clarabel paths: with the active-set warm path off, allocations equal solver calls.
#[test]
fn osc_update_allocations_are_counted() {
    let (count, _bytes, solver_calls, _warm) = count_allocations(OscSettings { active_set: false, ..OscSettings::default() });
    // Both kinds occur in this set: the unconstrained optimum returned directly, and Clarabel.
    assert!(solver_calls > 0 && solver_calls < 1000, "{solver_calls} solver calls in 1000 updates");
    // Our code allocates nothing. Clarabel 0.11.1's solve() allocates exactly one block per call:
    // its timers clear the "solve" timer's sub-timer map and rebuild a nested HashMap
    // (src/timers/timers.rs; there is no feature to turn the timers off). Pin that figure, so any
    // new allocation on our side fails this test.
    assert_eq!(count, solver_calls, "{count} allocations in 1000 updates with {solver_calls} solver calls");
}

/// The shipped settings (warm path on): the warm path is taken and allocates nothing; the
/// allocations are still exactly the Clarabel calls that remain (guesses that fail fall through).
#[test]
fn active_set_warm_path_allocates_nothing() {
    let (count, _bytes, solver_calls, warm) = count_allocations(OscSettings::default());
    assert!(warm > 0, "the warm path was never taken");
    assert_eq!(count, solver_calls, "{count} allocations in 1000 updates with {solver_calls} solver calls, {warm} warm");
}

/// 1000 updates on random states cycling through the modes; returns (allocations, bytes,
/// Clarabel calls, active-set paths). Every mode's solver is warmed first.
fn count_allocations(settings: OscSettings) -> (usize, usize, usize, usize) {
    let _guard = LOCK.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let cassie = common::cassie();
    let mut osc = common::osc(&cassie, settings);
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
    let (mut solved, mut solver_calls, mut warm) = (0, 0, 0);
    for i in 0..n {
        let (q, v) = &states[i % states.len()];
        let (mode, stance) = common::MODES[(i / 7) % 4];
        let out = osc.update(&cassie, &mut data, &common::input(q, v, &refs, mode, stance, 0.5, Some(i % 2)));
        solved += usize::from(out.status.is_usable());
        solver_calls += osc.solve_path(stance).solver_calls() as usize;
        warm += usize::from(osc.solve_path(stance) == osc::SolvePath::ActiveSet);
    }
    alloc_counter::disarm();
    let (count, bytes) = (alloc_counter::count(), alloc_counter::bytes());
    eprintln!("{count} allocations ({bytes} bytes) in {n} OSC updates, {solver_calls} solver calls, {warm} active-set paths");
    assert_eq!(solved, n);
    (count, bytes, solver_calls, warm)
}
