//! Decoder fuzzing with proptest: random lengths and bytes, and mutations of a valid packet.
//! No input may panic; anything accepted must re-encode to an equal struct.
//!
//! `cargo test -p cassie-io --test fuzz` runs 3 × 20 000 cases; the recorded 1e6 run is
//! `cargo test -p cassie-io --test fuzz -- --ignored` (3 × 1 000 000 cases).
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic
mod common;
use cassie_io::*;
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use std::sync::atomic::{AtomicU64, Ordering};

fn check_out(bytes: &[u8], accepted: &AtomicU64) -> Result<(), TestCaseError> {
    match CassieOut::decode(bytes) {
        Ok(o) => {
            accepted.fetch_add(1, Ordering::Relaxed);
            prop_assert_eq!(CassieOut::decode(&o.encode()), Ok(o));
        }
        Err(e) => {
            let _ = e.to_string(); // Display must not panic either
        }
    }
    Ok(())
}

fn run(cases: u32) {
    let config = Config { cases, failure_persistence: None, ..Config::default() };
    let valid = common::sample_out().encode();
    let accepted = AtomicU64::new(0);

    // 1. Any length, any bytes.
    let mut runner = TestRunner::new(config.clone());
    runner.run(&proptest::collection::vec(any::<u8>(), 0..1600), |b| check_out(&b, &accepted)).unwrap();
    // 2. A valid packet with 1..8 bytes overwritten (reaches the range checks and the Ok path).
    let mut runner = TestRunner::new(config.clone());
    let strat = proptest::collection::vec((0..CASSIE_OUT_PACKED_LEN, any::<u8>()), 1..8);
    runner
        .run(&strat, |edits| {
            let mut b = valid;
            for (i, x) in edits {
                b[i] = x;
            }
            check_out(&b, &accepted)
        })
        .unwrap();
    // The mutations must reach the accept path, or the round-trip check above tested nothing.
    let accepted_mutations = accepted.load(Ordering::Relaxed);
    assert!(accepted_mutations > 0, "no mutated packet was accepted in {cases} cases");
    // 3. cassie_user_in_t: any length, any bytes.
    let mut runner = TestRunner::new(config);
    let accepted_in = AtomicU64::new(0);
    runner
        .run(&proptest::collection::vec(any::<u8>(), 0..120), |b| {
            if let Ok(u) = CassieUserIn::decode(&b) {
                accepted_in.fetch_add(1, Ordering::Relaxed);
                prop_assert_eq!(CassieUserIn::decode(&u.encode()), Ok(u));
            }
            Ok(())
        })
        .unwrap();
    // Any 58 bytes with finite torques decode: random lengths hit 58 about once in 120.
    assert!(accepted_in.load(Ordering::Relaxed) > 0, "no cassie_user_in_t was accepted in {cases} cases");
    eprintln!("fuzz: {} cases per strategy × 3, {} cassie_out_t accepted", cases, accepted.load(Ordering::Relaxed));
}

#[test]
fn fuzz_decoder() {
    run(20_000);
}

#[test]
#[ignore = "1e6 cases per strategy; run with --ignored (recorded in BENCHMARKS.md)"]
fn fuzz_decoder_1e6() {
    run(1_000_000);
}
