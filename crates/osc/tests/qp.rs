//! The QP's solution satisfies the authors' equations (dynamics, holonomic, contact), the friction
//! constraint and the torque limits, on random states in every mode and both friction models.
#![allow(clippy::unwrap_used, clippy::expect_used)]
mod common;

use nalgebra::SVector;
use osc::{FrictionModel, OscSettings, QpStatus, Stance};

fn check_solution(friction: FrictionModel) {
    let cassie = common::cassie();
    let settings = OscSettings { friction, ..OscSettings::default() };
    let mu = settings.mu;
    let mut osc = common::osc(&cassie, settings.clone());
    let mut data = common::data(&cassie);
    let mut rng = common::rng(7);
    let mut solved = 0;
    for trial in 0..40 {
        let (q, v) = common::random_state(&cassie, &mut rng);
        let refs = common::references(&mut rng);
        let (mode, stance) = if trial % 5 == 4 { (0, Stance::Double) } else { common::MODES[trial % 4] };
        let out = osc.update(&cassie, &mut data, &common::input(&q, &v, &refs, mode, stance, 0.0, None));
        assert!(out.status.is_usable(), "trial {trial}: {:?}", out.status);
        solved += 1;
        let sol = *osc.solution();
        let (m, h) = osc.dynamics_terms();
        let (jc, jc_dv) = osc.contact_jacobians();
        let (jh, jh_dv) = osc.holonomic_jacobian();
        // Dynamics (eq. 5): M v̇ + h̃ − B u − J_hᵀλ_h − J_cᵀλ_c = 0.
        let mut bu = SVector::<f64, 22>::zeros();
        for (k, &iv) in osc.motor_indices().iter().enumerate() {
            bu[iv] = out.u[k];
        }
        let mut jct_l = SVector::<f64, 22>::zeros();
        for foot in 0..2 {
            jct_l += jc[foot].transpose() * sol.lambda_c.fixed_rows::<6>(6 * foot);
        }
        let res = m * sol.vdot + h - bu - jh.transpose() * sol.lambda_h - jct_l;
        assert!(res.amax() < 1e-8 * (1.0 + h.amax()), "dynamics residual {}", res.amax());
        // Holonomic (eq. 6).
        let hol = jh * sol.vdot + jh_dv;
        assert!(hol.amax() < 1e-8 * (1.0 + jh_dv.amax()), "holonomic residual {}", hol.amax());
        // Soft contact: ε = −(J_c v̇ + J̇_c v) on the active rows.
        let mut e = 0;
        for foot in 0..2 {
            if !stance.feet()[foot] {
                assert!(sol.lambda_c.fixed_rows::<6>(6 * foot).amax() == 0.0);
                continue;
            }
            for row in [1usize, 2, 3, 4, 5] {
                let eps = -((jc[foot].row(row) * sol.vdot)[0] + jc_dv[foot][row]);
                assert!((eps - sol.epsilon[e]).abs() < 1e-12);
                e += 1;
            }
            // Friction on each point, to solver tolerance.
            for p in 0..2 {
                let l = sol.lambda_c.fixed_rows::<3>(6 * foot + 3 * p);
                let tol = 1e-6 * (1.0 + l.z.abs());
                assert!(l.z >= -tol, "λz = {}", l.z);
                match friction {
                    FrictionModel::Pyramid => assert!(l.x.abs() <= mu * l.z + tol && l.y.abs() <= mu * l.z + tol, "{l}"),
                    FrictionModel::Cone => assert!((l.x * l.x + l.y * l.y).sqrt() <= mu * l.z + tol, "{l}"),
                }
            }
        }
        // Torque limits hold exactly (the command is clamped) and to tolerance in the QP.
        for k in 0..10 {
            assert!(out.u[k].abs() <= settings.torque_limits[k]);
        }
    }
    assert_eq!(solved, 40);
}

#[test]
fn pyramid_solution_satisfies_every_constraint() {
    check_solution(FrictionModel::Pyramid);
}

#[test]
fn cone_solution_satisfies_every_constraint() {
    check_solution(FrictionModel::Cone);
}

#[test]
fn nan_state_gives_fallback_not_panic() {
    let cassie = common::cassie();
    let mut osc = common::osc(&cassie, OscSettings::default());
    let mut data = common::data(&cassie);
    let mut rng = common::rng(8);
    let (q, v) = common::random_state(&cassie, &mut rng);
    let refs = common::references(&mut rng);
    let good = osc.update(&cassie, &mut data, &common::input(&q, &v, &refs, 0, Stance::Left, 0.0, None));
    assert!(good.status.is_usable());
    let mut qn = q.clone();
    qn[10] = f64::NAN;
    let bad = osc.update(&cassie, &mut data, &common::input(&qn, &v, &refs, 0, Stance::Left, 0.0, None));
    assert_eq!(bad.status, QpStatus::NanInput);
    assert_eq!(bad.command, osc::Command::DecayingLastGood);
    // The last good input decays toward zero: exp(−1 ms / 20 ms) per tick.
    let ratio = bad.u.norm() / good.u.norm();
    assert!((ratio - (-0.05f64).exp()).abs() < 1e-9 || good.u.norm() == 0.0, "{ratio}");
    let mut refs_nan = refs.clone();
    refs_nan[2].ydot.x = f64::INFINITY;
    let bad2 = osc.update(&cassie, &mut data, &common::input(&q, &v, &refs_nan, 0, Stance::Left, 0.0, None));
    assert_eq!(bad2.status, QpStatus::NanInput);
    // After many failures: damping, opposing the motor velocities.
    let mut last = bad2;
    for _ in 0..60 {
        last = osc.update(&cassie, &mut data, &common::input(&qn, &v, &refs, 0, Stance::Left, 0.0, None));
    }
    assert_eq!(last.command, osc::Command::Damping);
    for (k, &iv) in osc.motor_indices().iter().enumerate() {
        assert!(last.u[k] * v[iv] <= 0.0);
    }
}

#[test]
fn settings_from_toml_and_validation() {
    let s = OscSettings::from_toml_str("mu = 0.8\nfriction = \"cone\"\n[projection]\nenabled = false\n").unwrap();
    assert_eq!(s.mu, 0.8);
    assert_eq!(s.friction, FrictionModel::Cone);
    assert!(!s.projection.enabled);
    assert!(OscSettings::from_toml_str("mu = -1.0").is_err());
    assert!(OscSettings::from_toml_str("torque_limits = [1.0, 2.0]").is_err());
    assert!(OscSettings::from_toml_str("no_such_setting = 1").is_err());
}

/// Constraint screening returns the full problem's optimum: on random states in every mode and
/// both friction models, the screening and the always-full controllers agree to the solver's
/// tolerance, and every path occurs.
#[test]
fn constraint_screening_gives_the_full_problems_optimum() {
    use osc::SolvePath;
    let cassie = common::cassie();
    for friction in [FrictionModel::Pyramid, FrictionModel::Cone] {
        let mut paths = std::collections::HashMap::new();
        // The shipped torque limits and tighter ones, so that the box is active in some states.
        for limits in [OscSettings::default().torque_limits, vec![45.0; 10], vec![70.0; 10], vec![100.0; 10]] {
            let base = OscSettings { friction, torque_limits: limits, ..OscSettings::default() };
            let mut screening = common::osc(&cassie, OscSettings { screen_constraints: true, ..base.clone() });
            let mut full = common::osc(&cassie, OscSettings { screen_constraints: false, ..base.clone() });
            let mut data = common::data(&cassie);
            let mut rng = common::rng(91);
            for trial in 0..160 {
                let (q, v) = common::random_state(&cassie, &mut rng);
                let refs = common::references(&mut rng);
                let (mode, stance) = if trial % 5 == 4 { (0, Stance::Double) } else { common::MODES[trial % 4] };
                let input = common::input(&q, &v, &refs, mode, stance, 0.3, Some(trial % 2));
                // Same smoothing memory in both, so both see the same QP.
                screening.reset();
                full.reset();
                let a = screening.update(&cassie, &mut data, &input);
                let b = full.update(&cassie, &mut data, &input);
                assert!(a.status.is_usable() && b.status.is_usable(), "trial {trial}: {:?} {:?}", a.status, b.status);
                assert_eq!(full.solve_path(stance), SolvePath::Full);
                let path = screening.solve_path(stance);
                *paths.entry(path).or_insert(0) += 1;
                if path == SolvePath::Unconstrained {
                    assert_eq!(a.iterations, 0);
                }
                let (xa, xb) = (screening.qp_primal(stance), full.qp_primal(stance));
                let scale = 1.0 + xb.iter().fold(0.0f64, |m, x| m.max(x.abs()));
                let diff = xa.iter().zip(xb).fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
                // 5e-5: the interior-point tolerance on cone double-stance points, as in
                // tests/condensed_vs_full.rs.
                assert!(diff < 5e-5 * scale, "{friction:?} trial {trial} {stance:?} {path:?}: |Δx| = {diff:e} (scale {scale:e})");
            }
        }
        eprintln!("{friction:?}: paths {paths:?}");
        // (The fourth path, WithoutInputLimitsThenFull, is built on purpose in the next test.) The
        // active-set warm path (pyramid only) starts here from the previous random state's
        // working set; tests/active_set.rs tests it on its own.
        let must = match friction {
            FrictionModel::Pyramid => [SolvePath::Unconstrained, SolvePath::ActiveSet, SolvePath::Full],
            FrictionModel::Cone => [SolvePath::Unconstrained, SolvePath::WithoutInputLimits, SolvePath::Full],
        };
        for path in must {
            assert!(paths.get(&path).copied().unwrap_or(0) > 0, "{friction:?}: path {path:?} never taken: {paths:?}");
        }
        if friction == FrictionModel::Cone {
            assert_eq!(paths.get(&SolvePath::ActiveSet), None, "the warm path is for the pyramid only");
        }
    }
}

/// The screening's last resort: x̄ inside the input box, the friction-only optimum outside it.
/// A torque limit placed between the two forces that path, and the answer is still the full
/// problem's optimum (and respects the limit).
#[test]
fn screening_falls_back_to_the_full_problem_when_the_box_is_violated() {
    use osc::SolvePath;
    let cassie = common::cassie();
    let mut data = common::data(&cassie);
    let mut rng = common::rng(17);
    let wide = OscSettings { torque_limits: vec![1e4; 10], screen_constraints: false, ..OscSettings::default() };
    let mut probe = common::osc(&cassie, wide);
    let mut built = 0;
    for trial in 0..200 {
        let (q, v) = common::random_state(&cassie, &mut rng);
        let refs = common::references(&mut rng);
        let stance = if trial % 2 == 0 { Stance::Left } else { Stance::Right };
        let input = common::input(&q, &v, &refs, 2 * (trial % 2), stance, 0.0, None);
        probe.reset();
        if !probe.update(&cassie, &mut data, &input).status.is_usable() {
            continue;
        }
        // With wide limits the optimum is the friction-only one; x̄ is the unconstrained one.
        let (xbar, xf) = (probe.qp_shift(stance).to_vec(), probe.qp_primal(stance).to_vec());
        let Some(k) = (0..10).find(|&k| xf[k].abs() > xbar[k].abs() + 1.0) else { continue };
        let mut limits = vec![1e4; 10];
        limits[k] = 0.5 * (xf[k].abs() + xbar[k].abs());
        // The active-set warm path off: it would find this optimum before either Clarabel call.
        let settings = OscSettings { torque_limits: limits.clone(), active_set: false, ..OscSettings::default() };
        let mut screening = common::osc(&cassie, OscSettings { screen_constraints: true, ..settings.clone() });
        let mut full = common::osc(&cassie, OscSettings { screen_constraints: false, ..settings });
        let a = screening.update(&cassie, &mut data, &input);
        let b = full.update(&cassie, &mut data, &input);
        assert!(a.status.is_usable() && b.status.is_usable());
        assert_eq!(screening.solve_path(stance), SolvePath::WithoutInputLimitsThenFull, "trial {trial}");
        let (xa, xb) = (screening.qp_primal(stance), full.qp_primal(stance));
        let scale = 1.0 + xb.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let diff = xa.iter().zip(xb).fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
        assert!(diff < 2e-5 * scale, "trial {trial}: |Δx| = {diff:e}");
        assert!(xa[k].abs() <= limits[k] * (1.0 + 1e-6), "trial {trial}: |u_{k}| = {} > {}", xa[k].abs(), limits[k]);
        built += 1;
        if built == 5 {
            break;
        }
    }
    assert_eq!(built, 5, "could not build five cases");
}
