//! Leg kinematics against `dynamics` forward kinematics (at a rotated, translated base: the result
//! must not depend on it) and the Jacobian against central finite differences.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use dynamics::{Cassie, Data};
use estimator::{LegKinematics, NUM_JOINTS};
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random_joints(cassie: &Cassie, rng: &mut ChaCha8Rng) -> [f64; NUM_JOINTS] {
    let stand = cassie.keyframe("stand").unwrap();
    let mut j = [0.0; NUM_JOINTS];
    for k in 0..NUM_JOINTS {
        j[k] = stand[7 + k] + rng.random_range(-0.2..0.2);
    }
    j
}

#[test]
fn position_matches_dynamics_fk_at_any_base_pose() {
    let cassie = Cassie::shipped().unwrap();
    let mut legs = LegKinematics::new(&cassie, 0.017).unwrap();
    let mut data = Data::new(&cassie.model);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for _ in 0..50 {
        let joints = random_joints(&cassie, &mut rng);
        let feet = *legs.update(&joints).unwrap();
        // A random base pose: the relative position in the IMU frame must be the same.
        let rot = UnitQuaternion::from_euler_angles(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-3.0..3.0));
        let mut q = vec![0.0; 23];
        q[..3].copy_from_slice(&[rng.random_range(-5.0..5.0), rng.random_range(-5.0..5.0), rng.random_range(0.0..2.0)]);
        let c = rot.quaternion();
        q[3..7].copy_from_slice(&[c.w, c.i, c.j, c.k]);
        q[7..].copy_from_slice(&joints);
        dynamics::forward_kinematics(&cassie.model, &mut data, &q).unwrap();
        let (r_imu, p_imu) = dynamics::frame_placement(&cassie.model, &data, cassie.imu_frame).unwrap();
        for f in 0..2 {
            let (fr, p_c) = dynamics::frame_placement(&cassie.model, &data, cassie.contacts[f][1].frame).unwrap();
            let _ = fr;
            let expected = r_imu.transpose() * (p_c - p_imu);
            assert!((feet[f].p_rel - expected).norm() < 1e-12, "foot {f}: {} vs {}", feet[f].p_rel, expected);
        }
    }
    // Stand keyframe: rear points below the IMU by about the pelvis height minus the IMU offset.
    let stand = cassie.keyframe("stand").unwrap();
    let mut joints = [0.0; NUM_JOINTS];
    joints.copy_from_slice(&stand[7..]);
    let feet = legs.update(&joints).unwrap();
    for (f, foot) in feet.iter().enumerate() {
        assert!((foot.p_rel.z - (-(stand[2] - 0.07996))).abs() < 1e-6, "foot {f} z = {}", foot.p_rel.z);
        assert!(foot.p_rel.y * if f == 0 { 1.0 } else { -1.0 } > 0.05, "left foot at +y, right at −y");
    }
}

#[test]
fn jacobian_matches_finite_differences_and_cov_is_j_sigma2_jt() {
    let cassie = Cassie::shipped().unwrap();
    let sigma = 0.017;
    let mut legs = LegKinematics::new(&cassie, sigma).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for _ in 0..20 {
        let joints = random_joints(&cassie, &mut rng);
        let feet = *legs.update(&joints).unwrap();
        let h = 1e-6;
        for k in 0..NUM_JOINTS {
            let mut jp = joints;
            jp[k] += h;
            let plus = *legs.update(&jp).unwrap();
            jp[k] -= 2.0 * h;
            let minus = *legs.update(&jp).unwrap();
            for f in 0..2 {
                let fd: Vector3<f64> = (plus[f].p_rel - minus[f].p_rel) / (2.0 * h);
                let col: Vector3<f64> = feet[f].jacobian.column(k).into_owned();
                assert!((fd - col).norm() < 1e-8, "foot {f} joint {k}: fd {fd} vs J {col}");
            }
        }
        for f in 0..2 {
            let j = feet[f].jacobian;
            let expected: Matrix3<f64> = j * j.transpose() * (sigma * sigma);
            assert!((feet[f].cov - expected).norm() < 1e-15);
            assert_eq!(feet[f].cov, feet[f].cov.transpose());
            // Each leg's point depends only on its own 8 joints.
            let other = if f == 0 { 8..16 } else { 0..8 };
            for c in other {
                assert_eq!(j.column(c).norm(), 0.0, "foot {f} depends on joint {c}");
            }
        }
    }
}

#[test]
fn rejects_non_finite_joints_and_keeps_last_result() {
    let cassie = Cassie::shipped().unwrap();
    let mut legs = LegKinematics::new(&cassie, 0.017).unwrap();
    let mut joints = [0.0; NUM_JOINTS];
    joints.copy_from_slice(&cassie.keyframe("stand").unwrap()[7..]);
    let good = *legs.update(&joints).unwrap();
    joints[3] = f64::NAN;
    assert_eq!(legs.update(&joints).unwrap_err(), estimator::LegKinematicsFault::NonFiniteJoint(3));
    assert_eq!(*legs.feet(), good);
    assert!(LegKinematics::new(&cassie, -1.0).is_err());
    assert!(LegKinematics::new(&cassie, f64::NAN).is_err());
}
