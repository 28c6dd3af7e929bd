//! Propagation: invariance of A, Φ = exp(A dt), first-order error propagation, and the
//! block-structured covariance update against dense products.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{sample_covariance, sample_state, truth_step};
use estimator::state::{ACCEL_BIAS, CONTACT, GYRO_BIAS, POS, ROT, VEL};
use estimator::{Covariance, EkfSettings, EkfStatus, ErrorVector, Iekf, error_dynamics_matrix, lie::skew, transition_matrix};
use nalgebra::{DMatrix, Vector3};

fn g() -> Vector3<f64> {
    Vector3::new(0.0, 0.0, -9.81)
}

/// Test 3: the 15×15 non-bias part of A is identical at two very different estimates; the only
/// state-dependent blocks are in the bias columns, and they are −Adj_X̂'s input columns.
#[test]
fn error_dynamics_are_state_independent_except_bias_columns() {
    let (x1, x2) = (sample_state(0.3), sample_state(-1.7));
    let (a1, a2) = (error_dynamics_matrix(&x1, &g()), error_dynamics_matrix(&x2, &g()));
    assert_eq!(a1.fixed_view::<15, 15>(0, 0), a2.fixed_view::<15, 15>(0, 0));
    assert_eq!(a1.fixed_view::<3, 3>(VEL, ROT), skew(&g()));
    // Which 3×3 blocks differ between the two estimates: exactly these five.
    let expected =
        [(ROT, GYRO_BIAS), (VEL, GYRO_BIAS), (VEL, ACCEL_BIAS), (POS, GYRO_BIAS), (CONTACT[0], GYRO_BIAS), (CONTACT[1], GYRO_BIAS)];
    for bi in 0..7 {
        for bj in 0..7 {
            let (r, c) = (3 * bi, 3 * bj);
            let differs = a1.fixed_view::<3, 3>(r, c) != a2.fixed_view::<3, 3>(r, c);
            assert_eq!(differs, expected.contains(&(r, c)), "block ({r},{c})");
        }
    }
    for x in [&x1, &x2] {
        let a = error_dynamics_matrix(x, &g());
        let r = x.rotation;
        assert!((a.fixed_view::<3, 3>(ROT, GYRO_BIAS) + r).norm() == 0.0);
        assert!((a.fixed_view::<3, 3>(VEL, GYRO_BIAS) + skew(&x.velocity) * r).norm() == 0.0);
        assert!((a.fixed_view::<3, 3>(VEL, ACCEL_BIAS) + r).norm() == 0.0);
        assert!((a.fixed_view::<3, 3>(POS, GYRO_BIAS) + skew(&x.position) * r).norm() == 0.0);
    }
}

/// Φ from the block closed form equals a 30-term Taylor series of exp(A dt).
#[test]
fn transition_matrix_is_exp_of_a_dt() {
    let x = sample_state(0.8);
    let dt = 0.005;
    let ad = error_dynamics_matrix(&x, &g()) * dt;
    let mut term = Covariance::identity();
    let mut series = Covariance::identity();
    for k in 1..30 {
        term = term * ad / k as f64;
        series += term;
    }
    let phi = transition_matrix(&x, &g(), dt);
    assert!((phi - series).amax() < 1e-15, "{}", (phi - series).amax());
}

/// The true error after one discrete step from X_true = Exp(ε ξ0)·X̂ matches Φ ξ0 to first order.
/// Tolerance: 1% of the first-order change (Φ − I)ξ0; a sign error in any A block breaks it.
#[test]
fn error_propagates_with_phi() {
    let x_hat = sample_state(0.5);
    let dt = 0.005;
    let e0 = ErrorVector::from_fn(|i, _| 1e-6 * (1.0 + (i as f64 * 1.3).sin()));
    let mut x_true = x_hat;
    x_true.retract(&e0);
    let (w_m, a_m) = (Vector3::new(0.4, -0.3, 0.8), Vector3::new(1.0, 0.5, 9.0));
    let mut est = x_hat;
    truth_step(&mut est, &(w_m - x_hat.gyro_bias), &(a_m - x_hat.accel_bias), &g(), dt);
    let mut tru = x_true;
    truth_step(&mut tru, &(w_m - x_true.gyro_bias), &(a_m - x_true.accel_bias), &g(), dt);
    let e1 = est.error_to(&tru);
    let phi = transition_matrix(&x_hat, &g(), dt);
    let change = ((phi - Covariance::identity()) * e0).norm();
    let mismatch = (e1 - phi * e0).norm();
    eprintln!("first-order check: mismatch {mismatch:e}, change {change:e}");
    assert!(mismatch < 0.01 * change, "mismatch {mismatch:e}, change {change:e}");
}

/// The filter's P⁺ equals the dense Φ (P + Adj Q Adjᵀ dt + Q_θ dt) Φᵀ built from scratch.
#[test]
fn covariance_propagation_matches_dense_products() {
    let s = EkfSettings::default();
    let mut ekf = Iekf::new(s).unwrap();
    let x = sample_state(0.2);
    let p0 = sample_covariance(0.9);
    assert_eq!(ekf.set_state(x, p0), EkfStatus::Ok);
    let dt = 0.0005;
    let (w, a) = (Vector3::new(0.1, 0.2, -0.3), Vector3::new(0.3, -0.2, 9.7));
    assert_eq!(ekf.propagate(&w, &a, dt), EkfStatus::Ok);
    // Dense Adjoint of SE_4(3): rows [R; [v]×R, R; [p]×R, 0, R; [d]×R, 0, 0, R].
    let mut adj = DMatrix::<f64>::zeros(15, 15);
    let r = x.rotation;
    let lever = [None, Some(x.velocity), Some(x.position), Some(x.contacts[0]), Some(x.contacts[1])];
    for (b, l) in lever.iter().enumerate() {
        adj.view_mut((3 * b, 3 * b), (3, 3)).copy_from(&r);
        if let Some(l) = l {
            adj.view_mut((3 * b, 0), (3, 3)).copy_from(&(skew(l) * r));
        }
    }
    let mut qc = DMatrix::<f64>::zeros(15, 15);
    for (b, std) in [(0, s.gyro_noise_std), (1, s.accel_noise_std), (3, s.contact_noise_std), (4, s.contact_noise_std)] {
        for k in 0..3 {
            qc[(3 * b + k, 3 * b + k)] = std * std;
        }
    }
    let mut qbar = DMatrix::<f64>::zeros(21, 21);
    qbar.view_mut((0, 0), (15, 15)).copy_from(&(&adj * qc * adj.transpose()));
    for k in 0..3 {
        qbar[(15 + k, 15 + k)] = s.gyro_bias_noise_std.powi(2);
        qbar[(18 + k, 18 + k)] = s.accel_bias_noise_std.powi(2);
    }
    let phi = DMatrix::from_column_slice(21, 21, transition_matrix(&x, &g(), dt).as_slice());
    let pd = DMatrix::from_column_slice(21, 21, p0.as_slice());
    let dense = &phi * (pd + qbar * dt) * phi.transpose();
    let got = DMatrix::from_column_slice(21, 21, ekf.covariance().as_slice());
    assert!((&got - &dense).amax() < 1e-15, "{}", (got - dense).amax());
}
