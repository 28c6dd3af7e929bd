//! The active-set warm path (pyramid friction, `OscSettings::active_set`) returns the full
//! problem's optimum: against the always-full controller (Clarabel on the full problem every
//! update) on random states in every mode and on the recorded running sequence, where it is
//! taken; and a wrong working set falls back to Clarabel with the same answer.
#![allow(clippy::unwrap_used, clippy::expect_used)]
mod common;
#[allow(dead_code)]
#[path = "../benches/recorded.rs"]
mod recorded;

use osc::{Osc, OscSettings, SolvePath, Stance};

/// The modes and the FSM mode index each is run with.
const STANCES: [(usize, Stance); 4] = [(0, Stance::Left), (1, Stance::Flight), (2, Stance::Right), (0, Stance::Double)];

/// max |xa − xb| and the scale 1 + max |xb|.
fn diff(xa: &[f64], xb: &[f64]) -> (f64, f64) {
    let scale = 1.0 + xb.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    (xa.iter().zip(xb).fold(0.0f64, |m, (p, q)| m.max((p - q).abs())), scale)
}

/// The two controllers' last solutions of `stance` agree to the screening tests' tolerance
/// (5e-5 relative, tests/qp.rs).
fn assert_same(a: &Osc, b: &Osc, stance: Stance, what: &str) {
    let (d, scale) = diff(a.qp_primal(stance), b.qp_primal(stance));
    assert!(d < 5e-5 * scale, "{what} {stance:?} {:?}: |Δx| = {d:e} (scale {scale:e})", a.solve_path(stance));
}

/// Slack b′ − A y of every row at the last solution of `stance` (the solver's variable y).
fn slacks(osc: &Osc, stance: Stance) -> Vec<f64> {
    let (_, _, a, b, _) = osc.problem_data(stance);
    let y = osc.solver_primal(stance);
    let mut s = b.to_vec();
    for c in 0..a.n {
        for k in a.colptr[c]..a.colptr[c + 1] {
            s[a.rowval[k]] -= a.nzval[k] * y[c];
        }
    }
    s
}

/// Random states in every mode, with the shipped and tighter torque limits (so that the box is
/// active too, in flight as well): the warm path's answer equals the full problem's (Clarabel at
/// the shipped tolerance, and at 1e-10), and solving the same problem a second time (its working set now the optimum's active rows) takes the warm path in every mode.
#[test]
fn warm_path_gives_the_full_problems_optimum_in_every_mode() {
    let cassie = common::cassie();
    let mut data = common::data(&cassie);
    let mut taken = [0; 4];
    let mut constrained = [0; 4];
    // 15 N·m: flight's only constraints are the box, which the random states reach only there.
    for limits in [OscSettings::default().torque_limits, vec![15.0; 10], vec![45.0; 10], vec![70.0; 10], vec![100.0; 10]] {
        let shipped_limits = limits[0] != 15.0;
        let base = OscSettings { torque_limits: limits, ..OscSettings::default() };
        let mut warm = common::osc(&cassie, base.clone());
        let mut full = common::osc(&cassie, OscSettings { screen_constraints: false, ..base.clone() });
        // Clarabel at 1e-10: with the 15 N·m box (up to ten active rows) the shipped 1e-7 leaves
        // x off by up to 2e-4 relative (a seen case: 3.7e-3 on a scale of 22, its cost 5e-5 above
        // the warm path's, which equals this reference to 5e-7).
        let tight = OscSettings { screen_constraints: false, tol_gap: 1e-10, tol_feas: 1e-10, max_iter: 200, ..base };
        let mut reference = common::osc(&cassie, tight);
        let mut rng = common::rng(92);
        for trial in 0..80 {
            let (q, v) = common::random_state(&cassie, &mut rng);
            let refs = common::references(&mut rng);
            let (mode, stance) = STANCES[trial % 4];
            let input = common::input(&q, &v, &refs, mode, stance, 0.3, Some(trial % 2));
            full.reset();
            reference.reset();
            assert!(full.update(&cassie, &mut data, &input).status.is_usable());
            // (Solved or AlmostSolved: at 1e-10 Clarabel sometimes stops just short.)
            assert!(reference.update(&cassie, &mut data, &input).status.is_usable(), "trial {trial}");
            for pass in ["first", "second"] {
                // Same smoothing memory as the full controller: the same QP.
                warm.reset();
                let out = warm.update(&cassie, &mut data, &input);
                assert!(out.status.is_usable(), "trial {trial} {pass}: {:?}", out.status);
                let path = warm.solve_path(stance);
                if path == SolvePath::ActiveSet {
                    assert_eq!(out.iterations, 0);
                }
                // The warm path against both references; Clarabel's own paths against Clarabel's.
                if path == SolvePath::ActiveSet {
                    assert_same(&warm, &reference, stance, &format!("trial {trial} ({pass} solve, 1e-10 reference)"));
                }
                if path != SolvePath::ActiveSet || shipped_limits {
                    assert_same(&warm, &full, stance, &format!("trial {trial} ({pass} solve)"));
                }
                if pass == "second" && path != SolvePath::Unconstrained {
                    constrained[stance as usize] += 1;
                    taken[stance as usize] += usize::from(path == SolvePath::ActiveSet);
                }
            }
        }
    }
    eprintln!("second solves: warm path in {taken:?} of {constrained:?} constrained (flight, left, right, double)");
    for stance in Stance::ALL {
        assert!(taken[stance as usize] > 0, "{stance:?}: warm path never taken ({taken:?} of {constrained:?})");
    }
}

/// The recorded running states (1 and 2 m/s), replayed in time order as the controller sees
/// them: the warm path equals the full problem on every tick, is taken in both stance modes,
/// and saves Clarabel calls against screening without it (which never takes it).
#[test]
fn warm_path_on_the_recorded_tick_sequence() {
    let states = recorded::load().expect("recorded states");
    let (cassie, mut warm) = recorded::shipped_osc(true).expect("shipped osc");
    assert!(warm.settings().active_set, "the shipped settings have the warm path on");
    let (_, mut full) = recorded::shipped_osc(false).expect("shipped osc");
    let (_, base) = recorded::shipped_osc(true).expect("shipped osc");
    let settings = OscSettings { active_set: false, ..base.settings().clone() };
    let mut cold = Osc::new(&cassie, settings, base.objectives().to_vec()).expect("osc");
    let mut data = dynamics::Data::new(&cassie.model);
    let (mut taken, mut calls_warm, mut calls_cold) = ([0usize; 4], 0, 0);
    for (k, s) in states.iter().enumerate() {
        let input = s.input();
        let stance = s.stance();
        for osc in [&mut warm, &mut full, &mut cold] {
            let out = osc.update(&cassie, &mut data, &input);
            assert!(out.status.is_usable(), "tick {k}: {:?}", out.status);
        }
        assert_same(&warm, &full, stance, &format!("tick {k} ({} m/s, mode {})", s.speed, s.mode));
        taken[s.mode] += usize::from(warm.solve_path(stance) == SolvePath::ActiveSet);
        calls_warm += warm.solve_path(stance).solver_calls();
        calls_cold += cold.solve_path(stance).solver_calls();
        assert_ne!(cold.solve_path(stance), SolvePath::ActiveSet, "tick {k}: the warm path is off");
    }
    eprintln!(
        "{} ticks: warm path per mode (LS, LF, RS, RF) {taken:?}; Clarabel calls {calls_warm} with it, {calls_cold} without",
        states.len()
    );
    assert!(taken[0] > 0 && taken[2] > 0, "warm path not taken in both stance modes: {taken:?}");
    assert!(calls_warm < calls_cold, "{calls_warm} Clarabel calls with the warm path, {calls_cold} without");
}

/// A wrong working set: the optimum's active rows plus a row with clear slack at the optimum.
/// With no corrections allowed the warm path must reject it (an equality on an inactive row is
/// not the optimum) and Clarabel answers; with the shipped corrections the answer is the same
/// whichever path gives it. A rank-deficient guess (all rows of a stance foot's first point and
/// the box) gives the same answer too. Bad guesses are refused with an error.
#[test]
fn a_wrong_working_set_falls_back_to_clarabel() {
    let cassie = common::cassie();
    let mut data = common::data(&cassie);
    let base = OscSettings { torque_limits: vec![70.0; 10], ..OscSettings::default() };
    let mut strict = common::osc(&cassie, OscSettings { active_set_max_changes: 0, ..base.clone() });
    let mut shipped = common::osc(&cassie, base.clone());
    let mut full = common::osc(&cassie, OscSettings { screen_constraints: false, ..base });
    let mut rng = common::rng(93);
    let (mut built, mut recovered) = (0, 0);
    for trial in 0..300 {
        let (q, v) = common::random_state(&cassie, &mut rng);
        let refs = common::references(&mut rng);
        let (mode, stance) = [(0, Stance::Left), (2, Stance::Right), (0, Stance::Double)][trial % 3];
        let input = common::input(&q, &v, &refs, mode, stance, 0.0, None);
        full.reset();
        assert!(full.update(&cassie, &mut data, &input).status.is_usable());
        let b = full.problem_data(stance).3.to_vec();
        let s = slacks(&full, stance);
        let tight = |r: usize| s[r].abs() <= 1e-6 * (1.0 + b[r].abs());
        let active: Vec<usize> = (0..s.len()).filter(|&r| tight(r)).collect();
        let Some(loose) = (0..s.len()).find(|&r| s[r] > 1e-2 * (1.0 + b[r].abs())) else { continue };
        // A constrained optimum (else the unconstrained path answers before the warm path).
        if active.is_empty() || b.iter().all(|&x| x >= 0.0) {
            continue;
        }
        // The loose row first, so that it is never the one dropped as dependent.
        let mut guess = vec![loose];
        guess.extend_from_slice(&active);
        strict.reset();
        strict.set_active_set(stance, &guess).expect("guess");
        assert!(strict.update(&cassie, &mut data, &input).status.is_usable());
        let path = strict.solve_path(stance);
        assert!(path.solver_calls() > 0, "trial {trial}: the wrong guess {guess:?} was accepted ({path:?})");
        assert_same(&strict, &full, stance, &format!("trial {trial} (strict, wrong guess)"));
        // Clarabel's answer replaced the guess with the optimum's active rows.
        assert!(!strict.active_set(stance).contains(&loose), "trial {trial}: {:?}", strict.active_set(stance));
        shipped.reset();
        shipped.set_active_set(stance, &guess).expect("guess");
        assert!(shipped.update(&cassie, &mut data, &input).status.is_usable());
        assert_same(&shipped, &full, stance, &format!("trial {trial} (shipped, wrong guess)"));
        recovered += usize::from(shipped.solve_path(stance) == SolvePath::ActiveSet);
        // Rank deficient: the 20 box rows and the 5 rows of the first contact point on 16 or 22
        // variables.
        let deficient: Vec<usize> = (0..25).collect();
        strict.reset();
        strict.set_active_set(stance, &deficient).expect("guess");
        assert!(strict.update(&cassie, &mut data, &input).status.is_usable());
        assert_same(&strict, &full, stance, &format!("trial {trial} (rank-deficient guess)"));
        built += 1;
        if built == 12 {
            break;
        }
    }
    eprintln!("{built} wrong guesses; the shipped corrections recovered the warm path in {recovered}");
    assert_eq!(built, 12, "could not build twelve cases");
    assert!(recovered > 0, "the corrections never recovered from one extra row");
    // Bad guesses: a row the problem does not have, a repeated row.
    let rows = shipped.problem_data(Stance::Left).2.m;
    assert!(shipped.set_active_set(Stance::Left, &[rows]).is_err());
    assert!(shipped.set_active_set(Stance::Left, &[3, 3]).is_err());
}

#[test]
fn active_set_settings_are_validated() {
    let s = OscSettings::from_toml_str("active_set = false\nactive_set_max_changes = 5\n").unwrap();
    assert!(!s.active_set);
    assert_eq!(s.active_set_max_changes, 5);
    for bad in ["active_set_max_changes = 41", "active_set_tol = 0.0", "active_set_tol = 0.1", "active_set_tol = nan"] {
        assert!(OscSettings::from_toml_str(bad).is_err(), "{bad} accepted");
    }
    // Off for the cone model: no working set is kept.
    let cassie = common::cassie();
    let mut cone = common::osc(&cassie, OscSettings { friction: osc::FrictionModel::Cone, ..OscSettings::default() });
    assert!(cone.set_active_set(Stance::Left, &[0]).is_ok());
    assert!(cone.active_set(Stance::Left).is_empty());
}
