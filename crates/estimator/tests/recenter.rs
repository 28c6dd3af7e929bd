//! The filter's moving frame (`EkfSettings::recenter_distance`): moving the origin changes
//! neither the estimate nor its covariance in the world frame, the covariance it keeps is the
//! covariance of the error measured in the moved frame, and with it the estimate no longer
//! depends on where in the world the robot runs.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{sample_covariance, sample_state, truth_step};
use estimator::{ContactMeasurement, EkfSettings, EkfStatus, ErrorVector, Iekf, ImuState};
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

const DT: f64 = 0.0005;

fn far_state() -> ImuState {
    let mut x = sample_state(0.7);
    let c = Vector3::new(40.0, -25.0, 0.0);
    x.position += c;
    x.contacts = x.contacts.map(|d| d + c);
    x
}

#[test]
fn recentering_keeps_the_world_estimate_and_covariance() {
    let mut ekf = Iekf::new(EkfSettings::default()).unwrap();
    let (x, p) = (far_state(), sample_covariance(0.7));
    assert_eq!(ekf.set_state(x, p), EkfStatus::Ok);
    assert_eq!(ekf.origin(), Vector3::zeros());
    ekf.recenter();
    assert_eq!(ekf.origin(), Vector3::new(x.position.x, x.position.y, 0.0));
    assert!(ekf.local_state().position.xy().norm() < 1e-12);
    let (x1, p1) = (ekf.state(), ekf.covariance());
    assert!((x1.position - x.position).amax() < 1e-12 && (x1.contacts[1] - x.contacts[1]).amax() < 1e-12);
    assert!((p1 - p).amax() < 1e-12 * p.amax() * 1e4, "{}", (p1 - p).amax());
    // The local covariance is not the world one: the rotation error's lever moved.
    assert!((ekf.local_covariance() - p).amax() > 1e-3);
}

/// A reset far from the world origin puts P0 in a frame under the robot: the filter's covariance
/// is P0 itself, and the world one carries the lever of the distance.
#[test]
fn a_reset_far_away_takes_its_prior_about_the_robot() {
    let mut ekf = Iekf::new(EkfSettings::default()).unwrap();
    let p = Vector3::new(300.0, -200.0, 0.95);
    assert_eq!(ekf.reset([1.0, 0.0, 0.0, 0.0], p, Vector3::zeros()), EkfStatus::Ok);
    assert_eq!(ekf.origin(), Vector3::new(300.0, -200.0, 0.0));
    assert_eq!(*ekf.local_covariance(), ekf.initial_covariance());
    assert!((ekf.state().position - p).amax() < 1e-12);
    let s = EkfSettings::default();
    // World position variance along x: P0 plus the yaw prior times the 200 m lever in y.
    let want = s.p0_position + s.p0_rotation * 200.0 * 200.0;
    assert!((ekf.covariance()[(6, 6)] - want).abs() < 1e-9 * want, "{} vs {want}", ekf.covariance()[(6, 6)]);
}

/// Independent of the transform's algebra: take a true state X = Exp(ξ)·X̂ (a finite error),
/// move both to the new frame, measure the error there with `error_to` (the group logarithm).
/// The filter's moved covariance of P = ξξᵀ must be ξ'ξ'ᵀ (the adjoint is linear: exact).
#[test]
fn the_moved_covariance_is_that_of_the_error_measured_in_the_moved_frame() {
    let x_hat = far_state();
    let mut xi = ErrorVector::from_fn(|i, _| 0.02 * ((i * 13 + 5) as f64).sin());
    xi.fixed_rows_mut::<3>(0).copy_from(&Vector3::new(0.03, -0.02, 0.05)); // rotation error (rad)
    let mut truth = x_hat;
    truth.retract(&xi);
    let mut ekf = Iekf::new(EkfSettings::default()).unwrap();
    assert_eq!(ekf.set_state(x_hat, xi * xi.transpose()), EkfStatus::Ok);
    assert!((ekf.state().error_to(&truth) - xi).amax() < 1e-9);
    ekf.recenter();
    let o = ekf.origin();
    let mut truth_local = truth;
    truth_local.position -= o;
    truth_local.contacts = truth.contacts.map(|d| d - o);
    let xi_local = ekf.local_state().error_to(&truth_local);
    // Far from the origin, the position rows change by o × ξ_R (tens of cm here).
    assert!((xi_local - xi).fixed_rows::<3>(6).norm() > 0.5);
    let want = xi_local * xi_local.transpose();
    assert!((ekf.local_covariance() - want).amax() < 1e-9, "{}", (ekf.local_covariance() - want).amax());
}

/// A walker at 2 m/s: noisy IMU (the filter's own noise levels), alternating stances of 0.25 s
/// with noisy leg kinematics, for 10 s (20 m). Starts at `start` (world), with P0 about the world
/// origin (`world_prior`) or about the robot (`Iekf::reset`). Returns the estimate's height error
/// series and its position at the end, relative to the start.
fn walk(start: Vector3<f64>, settings: EkfSettings, world_prior: bool) -> (Vec<f64>, Vector3<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut n3 = |std: f64| Vector3::from_fn(|_, _| std * rng.sample::<f64, _>(StandardNormal));
    let g = Vector3::from(settings.gravity);
    let mut truth = ImuState::new(
        UnitQuaternion::from_euler_angles(0.02, -0.03, 0.1),
        start + Vector3::new(0.0, 0.0, 0.95),
        Vector3::new(2.0, 0.0, 0.0),
    );
    let mut ekf = Iekf::new(settings).unwrap();
    if world_prior {
        // P0 about the world origin, whatever the frame (a moving one moves it exactly).
        let p0 = ekf.initial_covariance();
        assert_eq!(ekf.set_state(truth, p0), EkfStatus::Ok);
    } else {
        let q = truth.orientation.quaternion();
        assert_eq!(ekf.reset([q.w, q.i, q.j, q.k], truth.position, truth.velocity), EkfStatus::Ok);
    }
    let meas_cov = Matrix3::identity() * 1e-5;
    let mut foot = [Vector3::zeros(); 2];
    let mut heights = Vec::new();
    let steps = 20_000;
    for k in 0..steps {
        let t = k as f64 * DT;
        let w = Vector3::new(0.3 * (9.0 * t).sin(), 0.4 * (12.6 * t).cos(), 0.2 * (6.3 * t).sin());
        let acc = Vector3::new(0.8 * (12.6 * t).sin(), 0.5 * (6.3 * t).cos(), 3.0 * (12.6 * t).cos());
        let a = truth.rotation.transpose() * (acc - g);
        if k > 0 {
            let (wm, am) = (w + n3(settings.gyro_noise_std / DT.sqrt()), a + n3(settings.accel_noise_std / DT.sqrt()));
            assert_eq!(ekf.propagate(&wm, &am, DT), EkfStatus::Ok);
            truth_step(&mut truth, &w, &a, &g, DT);
        }
        let stance = (k / 500) % 2;
        if k % 500 == 0 {
            foot[stance] = Vector3::new(truth.position.x, truth.position.y + if stance == 0 { 0.1 } else { -0.1 }, 0.0);
        }
        let meas = [0, 1].map(|i| {
            if i == stance {
                ContactMeasurement {
                    in_contact: true,
                    p_rel: truth.rotation.transpose() * (foot[i] - truth.position) + n3(3e-3),
                    cov: meas_cov,
                }
            } else {
                ContactMeasurement::NONE
            }
        });
        assert_eq!(ekf.correct(&meas), EkfStatus::Ok);
        heights.push(ekf.state().position.z - truth.position.z);
    }
    (heights, ekf.state().position - start)
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

/// Without the ground prior the filter is equivariant under translations, so a fixed frame and a
/// moving one, from the same world prior, give the same estimate (to round-off). The prior's update leaves out its rotation
/// column, which is exact only near the frame's origin: in a fixed frame the same walk started
/// 360 m away ends metres off in height; in the moving frame, which starts under the robot and
/// moves at the same points of the walk, the start changes nothing (to round-off).
#[test]
fn with_a_moving_frame_the_estimate_does_not_depend_on_where_the_robot_is() {
    let far = Vector3::new(300.0, -200.0, 0.0);
    let fixed = EkfSettings { recenter_distance: 0.0, ..EkfSettings::default() };
    let moving = EkfSettings::default();
    assert!(moving.recenter_distance > 0.0);
    let (h_fixed, p_fixed) = walk(far, fixed, true);
    let (h_moving, p_moving) = walk(far, moving, true);
    let d = max_diff(&h_fixed, &h_moving);
    eprintln!("no ground prior: fixed vs moving frame, height {d:.2e} m, end position {:.2e} m", (p_fixed - p_moving).amax());
    assert!(d < 1e-6 && (p_fixed - p_moving).amax() < 1e-6);

    let prior = |s: EkfSettings| EkfSettings { ground_height_std: 0.006, ground_height: 0.0, ..s };
    let (h_origin, _) = walk(Vector3::zeros(), prior(moving), false);
    let (h_far, _) = walk(far, prior(moving), false);
    let (h_far_fixed, _) = walk(far, prior(fixed), false);
    let (d_moving, d_fixed) = (max_diff(&h_origin, &h_far), max_diff(&h_origin, &h_far_fixed));
    eprintln!("ground prior, started at the origin vs 360 m away: moving frame {d_moving:.2e} m, fixed frame {d_fixed:.2e} m");
    assert!(d_moving < 1e-9, "{d_moving}");
    assert!(d_fixed > 0.1, "{d_fixed}");
}

/// The flat-ground prior at a touchdown, on a filter far from its frame's origin and on the same
/// filter recentered (the same world estimate and covariance, another frame). Applied at the
/// contact (`ground_prior_at_contact`), where its left-out rotation column vanishes, the two give
/// the same world estimate and covariance; applied in each filter's own frame, they do not (the
/// left-out column is the contact's lever from the origin, here tens of metres).
#[test]
fn the_ground_prior_at_the_contact_does_not_depend_on_the_frame() {
    let mut spread = [0.0; 2];
    for (k, at_contact) in [true, false].into_iter().enumerate() {
        let settings =
            EkfSettings { ground_height_std: 0.006, ground_prior_at_contact: at_contact, recenter_distance: 0.0, ..EkfSettings::default() };
        let mut x = far_state();
        x.active = [false, true];
        x.contacts[0] = Vector3::zeros();
        let mut p = sample_covariance(0.7);
        for i in 9..12 {
            for j in 0..21 {
                p[(i, j)] = 0.0;
                p[(j, i)] = 0.0;
            }
        }
        let mut fixed = Iekf::new(settings).unwrap();
        assert_eq!(fixed.set_state(x, p), EkfStatus::Ok);
        let mut moved = fixed.clone();
        moved.recenter();
        let landing = Vector3::new(0.25, 0.12, -0.93);
        let keep = ContactMeasurement {
            in_contact: true,
            p_rel: x.rotation.transpose() * (x.contacts[1] - x.position),
            cov: Matrix3::identity() * 1e-5,
        };
        let land = ContactMeasurement { in_contact: true, p_rel: landing, cov: Matrix3::identity() * 1e-5 };
        for ekf in [&mut fixed, &mut moved] {
            assert_eq!(ekf.correct(&[land, keep]), EkfStatus::Ok);
        }
        let (a, b) = (fixed.state(), moved.state());
        assert!(a.active[0] && b.active[0]);
        let dx = (a.position - b.position).amax().max((a.velocity - b.velocity).amax()).max((a.contacts[0] - b.contacts[0]).amax());
        let dp = (fixed.covariance() - moved.covariance()).amax();
        spread[k] = dx.max(dp);
    }
    assert!(spread[0] < 1e-9, "at the contact: the frames differ by {}", spread[0]);
    assert!(spread[1] > 1e-6, "in the filter's frame the prior depends on it: {}", spread[1]);
}
