//! Test 1: exact (noise-free) data. An analytic sinusoidal trajectory with analytic IMU readings
//! and two fixed contact points; and a stationary robot.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{Sinusoid, angle_between, body_rate_zyx, measure, rot_zyx, truth_step};
use estimator::{ContactMeasurement, EkfSettings, EkfStatus, ErrorVector, Iekf};

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

const DT: f64 = 0.0005;

fn cov() -> Matrix3<f64> {
    Matrix3::identity() * 1e-6
}

/// The Euler-rate formula used to synthesise the gyro agrees with a finite difference of R(t).
#[test]
fn synthetic_gyro_matches_finite_difference() {
    for &t in &[0.3, 1.7, 4.2] {
        let h = 1e-6;
        let (e0, de) = Sinusoid::euler(t);
        let (e1, _) = Sinusoid::euler(t + h);
        let w_fd = estimator::lie::so3_log(&(rot_zyx(&e0).transpose() * rot_zyx(&e1))) / h;
        assert!((w_fd - body_rate_zyx(&e0, &de)).amax() < 1e-5);
    }
}

/// Continuous analytic trajectory, IMU sampled at 2 kHz at the start of each interval (as the
/// filter assumes): errors are the O(dt) discretisation error of the first-order integration,
/// kept small by the kinematic corrections. Reached over 10 s: see the asserted bounds.
#[test]
fn tracks_analytic_trajectory() {
    let g = Vector3::new(0.0, 0.0, -9.81);
    let mut ekf = Iekf::new(EkfSettings::default()).unwrap();
    let x0 = Sinusoid::state(0.0);
    let q = x0.orientation.quaternion();
    assert_eq!(ekf.reset([q.w, q.i, q.j, q.k], x0.position, x0.velocity), EkfStatus::Ok);
    let feet = [Vector3::new(0.05, 0.13, 0.0), Vector3::new(0.05, -0.13, 0.0)];
    let (mut max_p, mut max_v, mut max_r) = (0.0f64, 0.0f64, 0.0f64);
    let steps = 20_000;
    for k in 0..steps {
        let t = k as f64 * DT;
        let (w, a) = Sinusoid::imu(t, &g);
        assert_eq!(ekf.propagate(&w, &a, DT), EkfStatus::Ok);
        let truth = Sinusoid::state(t + DT);
        let m = feet.map(|d| measure(&truth, &d, cov(), Vector3::zeros()));
        assert_eq!(ekf.correct(&m), EkfStatus::Ok);
        let st = ekf.state();
        if k > steps / 2 {
            max_p = max_p.max((st.position - truth.position).norm());
            max_v = max_v.max((st.velocity - truth.velocity).norm());
            max_r = max_r.max(angle_between(&st.rotation, &truth.rotation));
        }
    }
    eprintln!("analytic trajectory, last 5 s: |dp| {max_p:.3e} m, |dv| {max_v:.3e} m/s, |dR| {max_r:.3e} rad");
    assert!(max_p < 2e-4 && max_v < 1e-3 && max_r < 5e-4, "{max_p} {max_v} {max_r}");
}

/// Run the filter on exact data of its own discrete model (truth integrated with the same
/// formulas from analytic inputs, biased IMU) for `steps`, from initial error `e0` (velocity and
/// gyro bias only; accel bias known). Returns (final full error, tilt error, body-velocity error).
fn run_discrete(e0: &ErrorVector, steps: usize) -> (ErrorVector, f64, f64) {
    let g = Vector3::new(0.0, 0.0, -9.81);
    let mut truth = Sinusoid::state(0.0);
    truth.gyro_bias = Vector3::new(0.003, -0.002, 0.001);
    truth.accel_bias = Vector3::new(0.05, -0.04, 0.03);
    let feet = [Vector3::new(0.05, 0.13, 0.0), Vector3::new(0.05, -0.13, 0.0)];
    let mut ekf = Iekf::new(EkfSettings::default()).unwrap();
    let mut x0 = truth;
    x0.retract(e0);
    let p0 = ekf.initial_covariance();
    assert_eq!(ekf.set_state(x0, p0), EkfStatus::Ok);
    let mut tr = truth;
    for k in 0..steps {
        let t = k as f64 * DT;
        let (w, a) = Sinusoid::imu(t, &g);
        assert_eq!(ekf.propagate(&(w + truth.gyro_bias), &(a + truth.accel_bias), DT), EkfStatus::Ok);
        truth_step(&mut truth, &w, &a, &g, DT);
        let m = feet.map(|d| measure(&truth, &d, cov(), Vector3::zeros()));
        assert_eq!(ekf.correct(&m), EkfStatus::Ok);
        tr = truth;
        tr.contacts = feet;
        tr.active = [true, true];
    }
    let st = ekf.state();
    let tilt = (st.rotation.transpose() * Vector3::z() - tr.rotation.transpose() * Vector3::z()).norm();
    let vb = (st.rotation.transpose() * st.velocity - tr.rotation.transpose() * tr.velocity).norm();
    (st.error_to(&tr), tilt, vb)
}

/// Exact discrete data from the exact initial state: every innovation is zero up to round-off,
/// so the estimate follows the truth to numerical precision over 20 s (40 000 steps).
#[test]
fn exact_discrete_data_tracks_to_round_off() {
    let (err, _, _) = run_discrete(&ErrorVector::zeros(), 40_000);
    eprintln!("exact discrete data, exact start, 20 s: max |error| {:.2e}", err.amax());
    assert!(err.amax() < 1e-9, "{}", err.amax());
}

/// From a wrong velocity (0.1 m/s per axis) and gyro bias (2e-3 rad/s): the velocity transient
/// dies within a second; what remains after 20 s is the weakly observable tilt/accel-bias mode
/// (only ±0.4 rad of yaw excitation separates a tilt from an accel bias), which decays over tens
/// of seconds, and the unobservable yaw/position offset left by the transient.
#[test]
fn converges_from_initial_error() {
    let mut e = ErrorVector::zeros();
    for k in 3..6 {
        e[k] = 0.1;
    }
    e[15] = -0.002;
    let (err1, tilt1, vb1) = run_discrete(&e, 2_000);
    let (err20, tilt20, vb20) = run_discrete(&e, 40_000);
    eprintln!(
        "from initial error: at 1 s tilt {tilt1:.2e} rad, body vel {vb1:.2e} m/s; at 20 s tilt {tilt20:.2e} rad, body vel {vb20:.2e} m/s, |b_a err| {:.2e}, max |error| {:.2e} (1 s: {:.2e})",
        err20.fixed_rows::<3>(18).norm(),
        err20.amax(),
        err1.amax()
    );
    assert!(vb1 < 0.02 && vb20 < 3e-3 && tilt20 < 1e-3 && tilt20 < tilt1);
    assert!(err20.amax() < 0.02);
}

/// A robot standing still on flat ground with exact data stays put; with the filter's own noise
/// (seeded) it drifts less than the bound over 20 s.
#[test]
fn stationary_robot_stays_put() {
    let g = Vector3::new(0.0, 0.0, -9.81);
    let q = UnitQuaternion::from_euler_angles(0.02, -0.03, 0.7);
    let p = Vector3::new(0.0, 0.0, 0.95);
    let truth = estimator::ImuState::new(q, p, Vector3::zeros());
    let feet = [Vector3::new(0.05, 0.13, 0.0), Vector3::new(0.05, -0.13, 0.0)];
    let (w, a) = (Vector3::zeros(), q.inverse() * (-g));
    for noisy in [false, true] {
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let s = EkfSettings::default();
        let ng = Normal::new(0.0, s.gyro_noise_std / DT.sqrt()).unwrap();
        let na = Normal::new(0.0, s.accel_noise_std / DT.sqrt()).unwrap();
        let nm = Normal::new(0.0, 1e-3).unwrap();
        let mut n3 = |d: &Normal<f64>| Vector3::from_fn(|_, _| if noisy { d.sample(&mut rng) } else { 0.0 });
        let mut ekf = Iekf::new(s).unwrap();
        let qq = q.quaternion();
        assert_eq!(ekf.reset([qq.w, qq.i, qq.j, qq.k], p, Vector3::zeros()), EkfStatus::Ok);
        for _ in 0..40_000 {
            let (wn, an) = (w + n3(&ng), a + n3(&na));
            assert_eq!(ekf.propagate(&wn, &an, DT), EkfStatus::Ok);
            let m: [ContactMeasurement; 2] = [0, 1].map(|i| measure(&truth, &feet[i], Matrix3::identity() * 1e-6, Vector3::zeros()));
            let m = m.map(|mut mi| {
                mi.p_rel += n3(&nm);
                mi
            });
            assert_eq!(ekf.correct(&m), EkfStatus::Ok);
        }
        let out = ekf.pelvis_state();
        let drift = (ekf.state().position - p).norm();
        let vel = out.linear_velocity.norm();
        eprintln!("stationary 20 s (noisy={noisy}): drift {drift:.3e} m, |v| {vel:.3e} m/s");
        // With noise the position is a random walk driven mostly by the contact-noise model
        // (0.05 m/s/√Hz); the pelvis velocity carries the raw per-sample gyro noise × lever arm.
        if noisy {
            assert!(drift < 0.05 && vel < 0.15);
        } else {
            assert!(drift < 1e-12 && vel < 1e-12);
        }
    }
}
