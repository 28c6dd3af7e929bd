//! Conversions to and from the model's joint order, torques and IMU.
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic
mod common;
use cassie_io::model::{self, joint};
use cassie_io::*;
use common::sample_out;

#[test]
fn joint_state_maps_agility_fields_to_model_order() {
    let o = sample_out();
    let js = o.joint_state();
    let f = |x: f64| f64::from(x as f32);
    for leg in 0..2 {
        let b = leg * joint::PER_LEG;
        assert_eq!(js.position[b + joint::HIP_PITCH], f(0.4973));
        assert_eq!(js.position[b + joint::KNEE], f(-1.1997));
        assert_eq!(js.position[b + joint::TOE], f(-1.5968));
        assert_eq!(js.position[b + joint::ANKLE], f(1.4));
        assert_eq!(js.position[b + joint::KNEE_SPRING], 0.0);
        assert_eq!(js.position[b + joint::HEEL_SPRING], 0.0, "not measured");
    }
    assert_eq!(model::MEASURED.iter().filter(|m| !**m).count(), 2);
    assert!(!model::MEASURED[joint::HEEL_SPRING] && !model::MEASURED[8 + joint::HEEL_SPRING]);
}

#[test]
fn joint_state_round_trips_and_each_index_is_its_own_field() {
    for i in (0..16).filter(|&i| model::MEASURED[i]) {
        let mut js = JointState::default();
        js.position[i] = 0.125 + i as f64;
        js.velocity[i] = -0.5 - i as f64;
        let mut o = CassieOut::default();
        o.set_joint_state(&js);
        assert_eq!(o.joint_state(), js, "joint {i}");
    }
    // Individual mapping: left knee spring is shinJoint, right ankle is tarsusJoint.
    let mut o = CassieOut::default();
    o.left_leg.shin_joint.position = 0.1;
    o.right_leg.tarsus_joint.velocity = 2.0;
    o.right_leg.hip_yaw_drive.position = -0.2;
    let js = o.joint_state();
    assert_eq!((js.position[4], js.velocity[13], js.position[9]), (0.1, 2.0, -0.2));
}

#[test]
fn qv_joint_entries_and_offsets() {
    let o = sample_out();
    let mut q = [7.0; model::NQ];
    let mut v = [7.0; model::NV];
    o.write_joints_to_qv(&mut q, &mut v);
    assert_eq!(&q[..7], &[7.0; 7], "floating base untouched");
    assert_eq!(&v[..6], &[7.0; 6]);
    assert_eq!(q[7 + joint::KNEE], o.left_leg.knee_drive.position);
    assert_eq!(q[7 + 8 + joint::ANKLE], o.right_leg.tarsus_joint.position);
    assert_eq!(q[7 + joint::HEEL_SPRING], 7.0, "heel spring left to the estimator");
    let mut off = [0.0; 16];
    off[joint::KNEE] = 0.01;
    let js = o.joint_state_with_offsets(&JointOffsets::new(&off).unwrap());
    assert_eq!(js.position[joint::KNEE], o.left_leg.knee_drive.position + 0.01);
    assert_eq!(o.joint_state_with_offsets(&JointOffsets::ZERO), o.joint_state());
}

/// Offsets that are multiples of 2⁻¹² on angles that are too: every sum below is exact in f64.
fn exact_offsets() -> [f64; 16] {
    let mut off = [0.0; 16];
    for (i, o) in off.iter_mut().enumerate().filter(|(i, _)| model::MEASURED[*i]) {
        *o = (i as f64 - 7.5) * 25.0 / 4096.0; // −0.046 … +0.046 rad, a different one per joint
    }
    off
}

#[test]
fn an_offset_shifts_q_by_exactly_that_amount() {
    let off = exact_offsets();
    let offsets = JointOffsets::new(&off).unwrap();
    let o = sample_out();
    let raw = o.joint_state();
    let js = o.joint_state_with_offsets(&offsets);
    for i in 0..16 {
        assert_eq!(js.position[i] - raw.position[i], off[i], "{}", model::JOINT_NAMES[i]);
        assert_eq!(js.velocity[i], raw.velocity[i], "velocities are not offset");
    }
    // One joint at a time: only that joint moves.
    for i in (0..16).filter(|&i| model::MEASURED[i]) {
        let mut one = [0.0; 16];
        one[i] = 0.25;
        let js = o.joint_state_with_offsets(&JointOffsets::new(&one).unwrap());
        for k in 0..16 {
            assert_eq!(js.position[k] - raw.position[k], if k == i { 0.25 } else { 0.0 }, "offset {i}, joint {k}");
        }
    }
}

#[test]
fn offsets_round_trip_exactly_through_the_codec() {
    let offsets = JointOffsets::new(&exact_offsets()).unwrap();
    // Model angles on a 2⁻¹² grid (exact in f32 too), inside the encoders' ranges.
    let mut js = JointState::default();
    let stand = [0.0, 0.0, 0.5, -1.25, 0.0625, 1.5, 0.0, -1.625];
    for leg in 0..2 {
        for k in 0..8 {
            js.position[leg * 8 + k] = stand[k] + (k as f64) / 4096.0;
            js.velocity[leg * 8 + k] = 0.5 - k as f64 / 8.0;
        }
    }
    for i in (0..16).filter(|&i| !model::MEASURED[i]) {
        js.position[i] = 0.0;
        js.velocity[i] = 0.0;
    }
    let mut o = CassieOut::sim_default();
    o.set_joint_state_with_offsets(&js, &offsets);
    let bytes = o.encode();
    let back = CassieOut::decode(&bytes).unwrap();
    assert_eq!(back.encode(), bytes, "the wire struct itself is untouched by offsets");
    assert_eq!(back.joint_state_with_offsets(&offsets), js, "model angles survive encoder → wire → model");
    assert_ne!(back.joint_state(), js, "and the raw encoder values differ by the offsets");
}

#[test]
fn offsets_are_validated_naming_the_joint() {
    assert_eq!(JointOffsets::new(&[0.0; 15]), Err(JointOffsetError::WrongLength { expected: 16, got: 15 }));
    assert_eq!(JointOffsets::new(&[0.0; 17]), Err(JointOffsetError::WrongLength { expected: 16, got: 17 }));
    let at = |i: usize, v: f64| {
        let mut a = [0.0; 16];
        a[i] = v;
        JointOffsets::new(&a)
    };
    assert!(matches!(at(3, f64::NAN), Err(JointOffsetError::NonFinite { joint: "knee_left", .. })));
    assert!(matches!(at(15, f64::INFINITY), Err(JointOffsetError::NonFinite { joint: "toe_right", .. })));
    assert!(matches!(at(9, -0.31), Err(JointOffsetError::TooLarge { joint: "hip_yaw_right", value, .. }) if value == -0.31));
    assert!(matches!(at(6, 0.01), Err(JointOffsetError::Unmeasured { joint: "ankle_spring_joint_left", .. })));
    assert!(at(9, -0.3).is_ok(), "the bound itself is accepted");
    let e = at(5, 20.0).unwrap_err().to_string();
    assert!(e.contains("ankle_joint_left") && e.contains("20"), "{e}");
}

#[test]
fn torques_in_motor_order_joint_side() {
    let mut tau16 = [0.0; 16];
    for (i, t) in tau16.iter_mut().enumerate() {
        *t = i as f64;
    }
    let m = model::motor_torques_from_joint_forces(&tau16);
    assert_eq!(m, [0.0, 1.0, 2.0, 3.0, 7.0, 8.0, 9.0, 10.0, 11.0, 15.0]);
    let u = CassieUserIn::from_motor_torques(&m).unwrap();
    assert_eq!(u.torque, m, "cassie_user_in_t is joint side: no gear ratio");
    let back = u.joint_forces();
    for i in 0..16 {
        assert_eq!(back[i], if model::MOTOR_JOINT.contains(&i) { i as f64 } else { 0.0 });
    }
    let motor = model::joint_side_to_motor_side(&[25.0, 25.0, 16.0, 16.0, 50.0, 50.0, 25.0, 32.0, 16.0, 100.0]);
    assert_eq!(motor, [1.0, 1.0, 1.0, 1.0, 1.0, 2.0, 1.0, 2.0, 1.0, 2.0]);
    assert_eq!(model::motor_side_to_joint_side(&motor)[9], 100.0);
}

#[test]
fn torque_checked_and_clamped() {
    let mut t = [0.0; 10];
    t[3] = 300.0;
    assert_eq!(CassieUserIn::from_motor_torques(&t), Err(TorqueError::OverLimit { index: 3, value: 300.0, limit: 216.16 }));
    t[3] = 0.0;
    t[9] = f64::NAN;
    assert!(matches!(CassieUserIn::from_motor_torques(&t), Err(TorqueError::NonFinite { index: 9, .. })));
    let t = [-1000.0, 1000.0, -1000.0, 1000.0, -1000.0, f64::NAN, f64::INFINITY, 1.0, -1.0, 45.0];
    let u = CassieUserIn::from_motor_torques_clamped(&t);
    assert_eq!(u.torque, [-140.63, 140.63, -216.16, 216.16, -45.14, 0.0, 0.0, 1.0, -1.0, 45.0]);
}

#[test]
fn imu_fields_and_frames() {
    let o = sample_out();
    let imu = o.imu();
    assert_eq!(imu.orientation_wxyz, [1.0, 0.0, 0.0, 0.0]);
    assert_eq!(imu.accel, [0.0, 0.0, f64::from(9.81f32)], "gravity included, body z up");
    let mut o2 = CassieOut::default();
    o2.set_imu(&imu);
    assert_eq!(o2.imu(), imu);
}

#[test]
fn sim_default_is_valid_after_setting_a_standing_pose() {
    let mut o = CassieOut::sim_default();
    let mut js = JointState::default();
    for b in [0, 8] {
        js.position[b + joint::HIP_PITCH] = 0.4973;
        js.position[b + joint::KNEE] = -1.1997;
        js.position[b + joint::ANKLE] = 1.4;
        js.position[b + joint::TOE] = -1.5968;
    }
    js.position[joint::HIP_ROLL] = 0.0045;
    o.set_joint_state(&js);
    assert_eq!(validate::validate_out(&o, &OutLimits::default()), Ok(()));
    assert_eq!(o.motors()[3].gear_ratio, 16.0);
    assert_eq!(o.motors()[9].torque_limit, 45.14);
}
