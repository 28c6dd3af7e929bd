//! Test 2: statistical consistency. Monte Carlo runs with IMU noise, bias and contact random
//! walks and kinematic noise drawn from the filter's own (discretised) noise model; the average
//! NEES of the full 21-dimensional error (observable and unobservable directions) must lie in
//! the two-sided 95% chi-square bounds.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::truth_step;
use estimator::{ContactMeasurement, Covariance, EkfSettings, EkfStatus, ErrorVector, Iekf, ImuState};
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

const DT: f64 = 0.0005;
const RUNS: usize = 100;
const CHECKS: [usize; 4] = [200, 1000, 2000, 4000]; // steps: 0.1, 0.5, 1, 2 s

/// Wilson–Hilferty approximation of the chi-square quantile with k dof at standard-normal z.
fn chi2_quantile(k: f64, z: f64) -> f64 {
    let c = 2.0 / (9.0 * k);
    k * (1.0 - c + z * c.sqrt()).powi(3)
}

fn nvec(rng: &mut ChaCha8Rng, std: f64) -> Vector3<f64> {
    Vector3::from_fn(|_, _| std * <StandardNormal as Distribution<f64>>::sample(&StandardNormal, rng))
}

fn nees(e: &ErrorVector, p: &Covariance) -> f64 {
    let chol = p.cholesky().expect("P is positive definite with both contacts active");
    e.dot(&chol.solve(e))
}

/// One run; returns the NEES at each checkpoint.
fn run(seed: u64, s: &EkfSettings) -> [f64; CHECKS.len()] {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let g = Vector3::from(s.gravity);
    let mut ekf = Iekf::new(*s).unwrap();
    let p0 = ekf.initial_covariance();
    // Truth: start from the nominal state, draw the initial error ξ0 ~ N(0, P0).
    let mut truth = ImuState::new(UnitQuaternion::from_euler_angles(0.05, -0.02, 0.3), Vector3::new(0.0, 0.0, 0.9), Vector3::zeros());
    let feet = [Vector3::new(0.1, 0.13, 0.0), Vector3::new(0.1, -0.13, 0.0)];
    truth.contacts = feet;
    truth.active = [true, true];
    let e0 = ErrorVector::from_fn(|i, _| p0[(i, i)].sqrt() * rng.sample::<f64, _>(StandardNormal)); // P0 is diagonal
    let mut est = truth;
    est.active = [false, false];
    est.retract(&(-e0)); // X̂0 = Exp(−ξ0)·X0, b̂0 = b0 − ζ0
    assert_eq!(ekf.set_state(est, p0), EkfStatus::Ok);
    let meas_cov = Matrix3::from_diagonal(&Vector3::new(4e-6, 2.5e-5, 1e-5));
    let meas_std = meas_cov.map(f64::sqrt).diagonal();
    let mut out = [0.0; CHECKS.len()];
    for k in 0..=CHECKS[CHECKS.len() - 1] {
        let t = k as f64 * DT;
        let w = Vector3::new(0.6 * (2.0 * t).sin(), 0.4 * (1.5 * t).cos(), 0.5 * (0.7 * t).sin());
        let acc_des = Vector3::new(0.5 * (3.0 * t).sin(), 0.5 * (2.0 * t).cos(), 0.3 * (4.0 * t).sin());
        let a = truth.rotation.transpose() * (acc_des - g);
        if k > 0 {
            let w_m = w + truth.gyro_bias + nvec(&mut rng, s.gyro_noise_std / DT.sqrt());
            let a_m = a + truth.accel_bias + nvec(&mut rng, s.accel_noise_std / DT.sqrt());
            assert_eq!(ekf.propagate(&w_m, &a_m, DT), EkfStatus::Ok);
            truth_step(&mut truth, &w, &a, &g, DT);
            truth.gyro_bias += nvec(&mut rng, s.gyro_bias_noise_std * DT.sqrt());
            truth.accel_bias += nvec(&mut rng, s.accel_bias_noise_std * DT.sqrt());
            for d in truth.contacts.iter_mut() {
                *d += nvec(&mut rng, s.contact_noise_std * DT.sqrt());
            }
        }
        let feet_m = [0, 1].map(|i| {
            let n = Vector3::from_fn(|r, _| meas_std[r] * rng.sample::<f64, _>(StandardNormal));
            ContactMeasurement {
                in_contact: true,
                p_rel: truth.rotation.transpose() * (truth.contacts[i] - truth.position) + n,
                cov: meas_cov,
            }
        });
        assert_eq!(ekf.correct(&feet_m), EkfStatus::Ok);
        if let Some(j) = CHECKS.iter().position(|&c| c == k) {
            out[j] = nees(&ekf.state().error_to(&truth), &ekf.covariance());
        }
    }
    out
}

use rand::Rng;

#[test]
fn average_nees_within_chi_square_bounds() {
    let s = EkfSettings::default();
    let mut sum = [0.0; CHECKS.len()];
    for r in 0..RUNS {
        let n = run(1000 + r as u64, &s);
        for j in 0..CHECKS.len() {
            sum[j] += n[j];
        }
    }
    let dof = 21.0 * RUNS as f64;
    let (lo, hi) = (chi2_quantile(dof, -1.959964) / RUNS as f64, chi2_quantile(dof, 1.959964) / RUNS as f64);
    for j in 0..CHECKS.len() {
        let avg = sum[j] / RUNS as f64;
        eprintln!("t = {:.2} s: average NEES {avg:.2} (dim 21, 95% bounds [{lo:.2}, {hi:.2}], {RUNS} runs)", CHECKS[j] as f64 * DT);
        assert!(avg > lo && avg < hi, "t={}: {avg} not in [{lo}, {hi}]", CHECKS[j] as f64 * DT);
    }
}
