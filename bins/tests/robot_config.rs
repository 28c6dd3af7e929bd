//! The per-robot settings file: the shipped one, defaults, and every refusal naming the joint.
#![allow(clippy::expect_used, clippy::unwrap_used)]

use cassie_io::{JointOffsetError, JointOffsets};
use cassie_robot::robot_config::{RobotConfigError, RobotSettings};
use std::path::Path;

#[test]
fn the_shipped_file_is_all_zeros() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/robot.toml");
    let s = RobotSettings::from_file(&path).unwrap();
    assert_eq!(s.joint_offsets, JointOffsets::ZERO);
    assert_eq!(RobotSettings::from_toml_str("").unwrap(), RobotSettings::default(), "missing key: zeros");
}

fn offsets_toml(values: &[&str]) -> String {
    format!("joint_offsets = [{}]", values.join(", "))
}

#[test]
fn offsets_are_read_in_model_order() {
    let mut v = vec!["0.0"; 16];
    v[3] = "0.015";
    v[15] = "-0.25";
    let s = RobotSettings::from_toml_str(&offsets_toml(&v)).unwrap();
    assert_eq!(s.joint_offsets.as_array()[3], 0.015);
    assert_eq!(s.joint_offsets.as_array()[15], -0.25);
}

#[test]
fn bad_offsets_are_refused_with_the_joint_named() {
    let err = |v: &[&str]| RobotSettings::from_toml_str(&offsets_toml(v)).unwrap_err();
    assert!(matches!(err(&["0.0"; 15]), RobotConfigError::Offsets(JointOffsetError::WrongLength { expected: 16, got: 15 })));
    let mut v = vec!["0.0"; 16];
    v[2] = "nan";
    let e = err(&v);
    assert!(matches!(e, RobotConfigError::Offsets(JointOffsetError::NonFinite { joint: "hip_pitch_left", .. })), "{e}");
    v[2] = "0.0";
    v[13] = "-inf";
    assert!(matches!(err(&v), RobotConfigError::Offsets(JointOffsetError::NonFinite { joint: "ankle_joint_right", .. })));
    v[13] = "0.0";
    v[11] = "12.0"; // degrees
    let e = err(&v);
    assert!(e.to_string().contains("knee_right"), "{e}");
    v[11] = "0.0";
    v[14] = "0.01";
    assert!(matches!(err(&v), RobotConfigError::Offsets(JointOffsetError::Unmeasured { joint: "ankle_spring_joint_right", .. })));
    assert!(matches!(RobotSettings::from_toml_str("joint_offset = []"), Err(RobotConfigError::Toml(_))), "unknown key (typo)");
    assert!(matches!(RobotSettings::from_toml_str("joint_offsets = \"zero\""), Err(RobotConfigError::Toml(_))));
    assert!(matches!(RobotSettings::from_file(Path::new("/nonexistent/robot.toml")), Err(RobotConfigError::Io { .. })));
}
