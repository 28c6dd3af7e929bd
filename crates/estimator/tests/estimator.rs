//! `StateEstimator`: standing still at the stand keyframe (exact IMU and encoders), reset,
//! contact detection from the springs, time-step and bad-input handling, settings.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use dynamics::Cassie;
use estimator::{DtFault, EstimatorSettings, EstimatorStatus, ImuFault, PoseFault, SensorSample, StateEstimator};
use nalgebra::Vector3;

const DT: f64 = 0.0005;

fn cassie() -> &'static Cassie {
    static CASSIE: std::sync::OnceLock<Cassie> = std::sync::OnceLock::new();
    CASSIE.get_or_init(|| Cassie::shipped().unwrap())
}

fn stand() -> ([f64; 23], [f64; 16]) {
    let cassie = cassie();
    let mut q = [0.0; 23];
    q.copy_from_slice(cassie.keyframe("stand").unwrap());
    let mut j = [0.0; 16];
    j.copy_from_slice(&q[7..]);
    (q, j)
}

/// A standing sample with both springs compressed (in contact).
fn sample(t: f64, joints: [f64; 16]) -> SensorSample {
    let cassie = cassie();
    let mut j = joints;
    for f in 0..2 {
        j[cassie.knee_spring_v[f] - 6] = -0.03;
        j[cassie.heel_spring_v[f] - 6] = -0.03;
    }
    SensorSample { t, gyro: Vector3::zeros(), accel: Vector3::new(0.0, 0.0, 9.81), joint_position: j, joint_velocity: [0.0; 16] }
}

fn standing_estimator() -> (StateEstimator, [f64; 23], [f64; 16]) {
    let (q, j) = stand();
    let mut est = StateEstimator::new(cassie(), EstimatorSettings::default()).unwrap();
    assert_eq!(est.reset(&q, &[0.0; 22]), EstimatorStatus::Initialized);
    (est, q, j)
}

#[test]
fn standing_still_stays_put_with_both_feet_in_contact() {
    let (mut est, q0, j) = standing_estimator();
    assert_eq!(est.step(&sample(0.0, j), None).status, EstimatorStatus::Initialized);
    let mut out = *est.output();
    for k in 1..=4000 {
        out = est.step(&sample(k as f64 * DT, j), None);
        assert_eq!(out.status, EstimatorStatus::Ok, "tick {k}");
    }
    assert_eq!(out.contacts, [true, true]);
    // The measured springs differ from the keyframe's (zero) springs, so the kinematic feet moved
    // by a few mm; the pose must stay within that and the velocity must be ~0.
    for k in 0..3 {
        assert!((out.q[k] - q0[k]).abs() < 0.02, "position {k}: {} vs {}", out.q[k], q0[k]);
        assert!(out.v[k].abs() < 1e-6, "velocity {k}: {}", out.v[k]);
        assert!(out.v[3 + k].abs() < 1e-9, "angular velocity {k}");
    }
    let quat_err = (out.q[3] - 1.0).abs() + out.q[4].abs() + out.q[5].abs() + out.q[6].abs();
    assert!(quat_err < 1e-6, "orientation {:?}", &out.q[3..7]);
    assert_eq!(&out.q[7..], &sample(0.0, j).joint_position[..]);
    assert!(est.covariance().iter().all(|x| x.is_finite()));
    assert!(est.covariance()[(9, 9)] > 0.0, "left contact in the covariance");
}

#[test]
fn exact_standing_pose_is_reproduced_to_numerical_precision() {
    // Springs at the keyframe's values, contact forced by the FSM flag (sensed-or-expected).
    let (q0, j) = stand();
    let mut s = EstimatorSettings::default();
    s.ekf.contact.fusion = estimator::ContactFusion::SensedOrExpected;
    let mut est = StateEstimator::new(cassie(), s).unwrap();
    est.reset(&q0, &[0.0; 22]);
    let smp =
        |t| SensorSample { t, gyro: Vector3::zeros(), accel: Vector3::new(0.0, 0.0, 9.81), joint_position: j, joint_velocity: [0.0; 16] };
    let mut out = est.step(&smp(0.0), Some([true, true]));
    for k in 1..=2000 {
        out = est.step(&smp(k as f64 * DT), Some([true, true]));
    }
    assert_eq!(out.status, EstimatorStatus::Ok);
    assert_eq!(out.contacts, [true, true]);
    for k in 0..7 {
        assert!((out.q[k] - q0[k]).abs() < 1e-9, "q[{k}] = {} vs {}", out.q[k], q0[k]);
    }
    assert!(out.v[..6].iter().all(|x| x.abs() < 1e-9));
}

#[test]
fn contacts_follow_the_springs() {
    let (mut est, _, j) = standing_estimator();
    let cassie = cassie();
    est.step(&sample(0.0, j), None);
    assert_eq!(est.step(&sample(DT, j), None).contacts, [true, true]);
    let mut s = sample(2.0 * DT, j);
    s.joint_position[cassie.knee_spring_v[1] - 6] = 0.0; // right knee spring unloaded
    assert_eq!(est.step(&s, None).contacts, [true, false]);
    assert_eq!(est.step(&sample(3.0 * DT, j), None).contacts, [true, true]);
}

#[test]
fn bad_time_steps_are_rejected_and_the_state_is_held() {
    let (mut est, _, j) = standing_estimator();
    est.step(&sample(0.0, j), None);
    let good = est.step(&sample(DT, j), None);
    for (t, fault) in [(DT, DtFault::NonPositive), (0.0, DtFault::NonPositive), (f64::NAN, DtFault::NonFinite), (1.0, DtFault::TooLarge)] {
        let out = est.step(&sample(t, j), None);
        assert_eq!(out.status, EstimatorStatus::RejectedDt(fault), "t = {t}");
        assert_eq!(out.q[..7], good.q[..7]);
        assert_eq!(out.v[..3], good.v[..3]);
    }
    // After the jump to t = 1 the time base restarted there: the next regular tick is accepted.
    assert_eq!(est.step(&sample(1.0 + DT, j), None).status, EstimatorStatus::Ok);
}

#[test]
fn a_gap_of_lost_samples_is_bridged_on_the_last_imu_sample() {
    // Ballistic flight (springs unloaded: no contact, accelerometer reads zero specific force)
    // at 2.5 m/s forward: the exact motion is x = x0 + 2.5 t, z = z0 + v_z t − ½ g t². The samples
    // of 20 ms are lost (the robot link drops packets); the estimate must follow the flight through
    // the gap, not hold where it was (which would leave it 5 cm behind).
    let (q0, j) = stand();
    let mut est = StateEstimator::new(cassie(), EstimatorSettings::default()).unwrap();
    let v0 = [2.5, 0.0, 0.8];
    let mut v = [0.0; 22];
    v[..3].copy_from_slice(&v0);
    assert_eq!(est.reset(&q0, &v), EstimatorStatus::Initialized);
    let fly = |t: f64| SensorSample { t, gyro: Vector3::zeros(), accel: Vector3::zeros(), joint_position: j, joint_velocity: [0.0; 16] };
    let exact = |t: f64| [q0[0] + v0[0] * t, q0[2] + v0[2] * t - 0.5 * 9.81 * t * t];
    est.step(&fly(0.0), None);
    for k in 1..=20 {
        assert_eq!(est.step(&fly(k as f64 * DT), None).status, EstimatorStatus::Ok);
    }
    let t_after = 20.0 * DT + 0.02;
    let out = est.step(&fly(t_after), None);
    assert_eq!(out.status, EstimatorStatus::BridgedGap);
    assert!(out.status.is_ok());
    assert_eq!(out.contacts, [false, false]);
    let [x, z] = exact(t_after);
    assert!((out.q[0] - x).abs() < 1e-6 && (out.q[2] - z).abs() < 1e-6, "q {:?} vs exact x {x} z {z}", &out.q[..3]);
    assert!((out.v[2] - (v0[2] - 9.81 * t_after)).abs() < 1e-6, "v_z {}", out.v[2]);
    // The next regular tick is plain Ok again; a gap beyond max_gap is still rejected and held.
    assert_eq!(est.step(&fly(t_after + DT), None).status, EstimatorStatus::Ok);
    let held = *est.output();
    let far = t_after + DT + EstimatorSettings::default().ekf.max_gap + 1e-3;
    let out = est.step(&fly(far), None);
    assert_eq!(out.status, EstimatorStatus::RejectedDt(DtFault::TooLarge));
    assert_eq!(out.q[..7], held.q[..7]);
    // With bridging off (max_gap = max_dt) the 20 ms gap is rejected, as before.
    let mut s = EstimatorSettings::default();
    s.ekf.max_gap = s.ekf.max_dt;
    let mut est = StateEstimator::new(cassie(), s).unwrap();
    est.reset(&q0, &v);
    est.step(&fly(0.0), None);
    assert_eq!(est.step(&fly(0.02), None).status, EstimatorStatus::RejectedDt(DtFault::TooLarge));
}

#[test]
fn bad_sensor_values_never_panic_or_produce_nan() {
    let (mut est, _, j) = standing_estimator();
    est.step(&sample(0.0, j), None);
    let mut t = 0.0;
    let mut next = || {
        t += DT;
        sample(t, j)
    };
    let mut s = next();
    s.gyro.x = f64::NAN;
    assert_eq!(est.step(&s, None).status, EstimatorStatus::RejectedImu(ImuFault::NonFiniteGyro));
    let mut s = next();
    s.accel.z = f64::INFINITY;
    assert_eq!(est.step(&s, None).status, EstimatorStatus::RejectedImu(ImuFault::NonFiniteAccel));
    let mut s = next();
    s.accel.z = 1e4;
    assert_eq!(est.step(&s, None).status, EstimatorStatus::RejectedImu(ImuFault::AccelOutOfRange));
    let mut s = next();
    s.gyro.z = 1e3;
    assert_eq!(est.step(&s, None).status, EstimatorStatus::RejectedImu(ImuFault::GyroOutOfRange));
    let mut s = next();
    s.joint_position[5] = f64::NAN;
    let out = est.step(&s, None);
    assert_eq!(out.status, EstimatorStatus::RejectedEncoders(5));
    assert!(out.q.iter().chain(out.v.iter()).all(|x| x.is_finite()));
    let mut s = next();
    s.joint_velocity[2] = f64::NEG_INFINITY;
    assert_eq!(est.step(&s, None).status, EstimatorStatus::RejectedEncoders(2));
    let out = est.step(&next(), None);
    assert_eq!(out.status, EstimatorStatus::Ok);
    assert!(out.q.iter().chain(out.v.iter()).all(|x| x.is_finite()));
    assert!(est.covariance().iter().all(|x| x.is_finite()));
}

#[test]
fn reset_rejects_bad_poses_and_restarts_the_time_base() {
    let (mut est, q, j) = standing_estimator();
    let mut bad = q;
    bad[3] = 2.0;
    assert_eq!(est.reset(&bad, &[0.0; 22]), EstimatorStatus::RejectedPose(PoseFault::NonUnitQuaternion));
    bad = q;
    bad[0] = f64::NAN;
    assert_eq!(est.reset(&bad, &[0.0; 22]), EstimatorStatus::RejectedPose(PoseFault::NonFinite));
    est.step(&sample(5.0, j), None);
    est.step(&sample(5.0 + DT, j), None);
    let mut moved = q;
    moved[0] = 3.0;
    let mut v = [0.0; 22];
    v[0] = 0.5;
    v[5] = 0.1;
    assert_eq!(est.reset(&moved, &v), EstimatorStatus::Initialized);
    let out = est.output();
    assert!((out.q[0] - 3.0).abs() < 1e-12 && (out.v[0] - 0.5).abs() < 1e-12 && (out.v[5] - 0.1).abs() < 1e-12);
    assert_eq!(out.contacts, [false, false]);
    // Time may restart anywhere after a reset.
    assert_eq!(est.step(&sample(0.0, j), None).status, EstimatorStatus::Initialized);
}

#[test]
fn settings_from_toml() {
    let s =
        EstimatorSettings::from_toml_str("encoder_noise_std = 0.02\n[ekf]\ngyro_noise_std = 0.003\n[ekf.contact]\nknee_threshold = -0.02")
            .unwrap();
    assert_eq!(s.encoder_noise_std, 0.02);
    assert_eq!(s.ekf.gyro_noise_std, 0.003);
    assert_eq!(s.ekf.contact.knee_threshold, -0.02);
    assert_eq!(EstimatorSettings::from_toml_str("").unwrap(), EstimatorSettings::default());
    assert!(EstimatorSettings::from_toml_str("encoder_noise_std = -1.0").is_err());
    assert!(EstimatorSettings::from_toml_str("bogus = 1").is_err());
    assert!(EstimatorSettings::from_toml_str("[ekf]\nmax_dt = 0.0").is_err());
    assert_eq!(EstimatorStatus::RejectedDt(DtFault::TooLarge).as_str(), "rejected_dt_too_large");
}

#[test]
fn fsm_fusion_with_and_without_expected_contacts() {
    let (q, j) = stand();
    let mut s = EstimatorSettings::default();
    s.ekf.contact.fusion = estimator::ContactFusion::SensedAndExpected;
    let mut est = StateEstimator::new(cassie(), s).unwrap();
    est.reset(&q, &[0.0; 22]);
    est.step(&sample(0.0, j), None);
    // No FSM input: the sensed flags are used.
    assert_eq!(est.step(&sample(DT, j), None).contacts, [true, true]);
    // The FSM says the right foot is in swing: AND fusion drops it.
    assert_eq!(est.step(&sample(2.0 * DT, j), Some([true, false])).contacts, [true, false]);
}

/// The gait's touchdown detector (`[touchdown]`) runs on its own thresholds beside the filter's:
/// a landing that loads the knee spring only part way is a touchdown before it is a contact.
#[test]
fn touchdown_flags_follow_their_own_thresholds() {
    let settings = EstimatorSettings::from_toml_str(
        "[ekf.contact]\nknee_threshold = -0.1\nheel_threshold = -0.07\n[touchdown]\nknee_threshold = -0.03\nheel_threshold = 0.0",
    )
    .unwrap();
    let (q, j) = stand();
    let mut est = StateEstimator::new(cassie(), settings).unwrap();
    est.reset(&q, &[0.0; 22]);
    let cassie = cassie();
    let springs = |t: f64, knee: [f64; 2], heel: [f64; 2]| {
        let mut s = sample(t, j);
        for f in 0..2 {
            s.joint_position[cassie.knee_spring_v[f] - 6] = knee[f];
            s.joint_position[cassie.heel_spring_v[f] - 6] = heel[f];
        }
        s
    };
    est.step(&springs(0.0, [0.0, 0.0], [0.0, 0.0]), None);
    // Landing: the left knee spring at -0.04, its heel at -0.005, the right foot in the air.
    let o = est.step(&springs(DT, [-0.04, -0.01], [-0.005, -0.005]), None);
    assert_eq!((o.touchdown, o.contacts), ([true, false], [false, false]));
    // Deep stance: both detectors agree.
    let o = est.step(&springs(2.0 * DT, [-0.12, -0.01], [-0.09, -0.005]), None);
    assert_eq!((o.touchdown, o.contacts), ([true, false], [true, false]));
    // Unloaded: neither.
    let o = est.step(&springs(3.0 * DT, [0.0, 0.0], [0.0, 0.0]), None);
    assert_eq!((o.touchdown, o.contacts), ([false, false], [false, false]));
    // A bad touchdown setting is named with its table.
    let err = EstimatorSettings::from_toml_str("[touchdown]\nknee_threshold = nan").unwrap_err().to_string();
    assert!(err.contains("touchdown.knee_threshold"), "{err}");
    let err = EstimatorSettings::from_toml_str("[touchdown]\nrelease_margin = -1.0").unwrap_err().to_string();
    assert!(err.contains("touchdown.release_margin"), "{err}");
}

/// Standing on config/estimator.toml's thresholds (set for running stances): at the springs'
/// standing deflections in MuJoCo (knee −0.045, heel −0.034 rad) the filter's detector senses
/// nothing, and with a 0.05 m/s² accelerometer error the height runs off on the IMU alone. The
/// double-support latch makes both feet contacts after `standing_contact_samples` and holds the
/// height; a single loaded foot (a running stance) never latches; a foot that lifts drops out.
#[test]
fn standing_contact_holds_a_standing_robot_and_not_a_running_stance() {
    let shipped = include_str!("../../../config/estimator.toml");
    let base = EstimatorSettings::from_toml_str(shipped).unwrap();
    assert!(base.standing_contact_samples > 0, "config/estimator.toml turns the latch on");
    let (q, j) = stand();
    let cassie = cassie();
    let springs = |t: f64, knee: [f64; 2], heel: [f64; 2]| {
        let mut s = sample(t, j);
        s.accel.z += 0.05;
        for f in 0..2 {
            s.joint_position[cassie.knee_spring_v[f] - 6] = knee[f];
            s.joint_position[cassie.heel_spring_v[f] - 6] = heel[f];
        }
        s
    };
    let standing = ([-0.045, -0.045], [-0.034, -0.034]);
    let run = |n: u32, knee: [f64; 2], heel: [f64; 2], samples: u32| {
        let mut est = StateEstimator::new(cassie, EstimatorSettings { standing_contact_samples: n, ..base }).unwrap();
        est.reset(&q, &[0.0; 22]);
        let mut first = None;
        let mut z_half = f64::NAN;
        for k in 0..=samples {
            let o = est.step(&springs(k as f64 * DT, knee, heel), None);
            if first.is_none() && o.contacts == [true, true] {
                first = Some(k);
            }
            if k == samples / 2 {
                z_half = o.q[2];
            }
        }
        (est, first, z_half)
    };
    // 4000 samples: 2 s.
    let (off, first, _) = run(0, standing.0, standing.1, 4000);
    assert_eq!(first, None);
    let dz_off = (off.output().q[2] - q[2]).abs();
    assert!(dz_off > 0.05, "on the IMU alone: {dz_off}");
    let n = base.standing_contact_samples;
    let (on, first, z_half) = run(n, standing.0, standing.1, 4000);
    // The first sample sets the time base; the latch counts from the second.
    assert_eq!(first, Some(n));
    // The compressed springs shorten the legs against the keyframe by ~1 cm; the height then holds.
    let z = on.output().q[2];
    assert!((z - q[2]).abs() < 0.02 && (z - z_half).abs() < 1e-3, "latched: {z} at 2 s, {z_half} at 1 s, start {}", q[2]);
    // One foot loaded, the other in the air: no latch, no contact.
    let (single, first, _) = run(n, [-0.045, 0.0], [-0.034, 0.0], 4000);
    assert_eq!((first, single.output().contacts), (None, [false, false]));
    // Latched, then the right foot lifts: it drops out at once, the left stays.
    let (mut est, _, _) = run(n, standing.0, standing.1, 2 * n);
    let o = est.step(&springs((2 * n + 1) as f64 * DT, [-0.045, 0.0], [-0.034, 0.0]), None);
    assert_eq!(o.contacts, [true, false]);
}
