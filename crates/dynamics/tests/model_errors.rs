//! Every way a model file can be wrong gets a typed error naming what is wrong.
#![allow(clippy::unwrap_used, clippy::expect_used)]
mod common;

use dynamics::{Cassie, Data, Model, ModelBuildError, StateError, cassie, crba, nonlinear_effects};

const GOOD: &str = r#"<robot name="two">
  <link name="base"><inertial><mass value="2"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
  <link name="arm"><inertial><origin xyz="0 0 0.1"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="j" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>"#;

fn build(text: &str) -> Result<Model, ModelBuildError> {
    Model::from_urdf_str(text)
}

#[test]
fn good_model_builds() {
    let m = build(GOOD).unwrap();
    assert_eq!((m.nq, m.nv), (8, 7));
    assert!((m.total_mass() - 3.0).abs() < 1e-15);
}

#[test]
fn missing_parent_link() {
    let bad = GOOD.replace(r#"<parent link="base"/>"#, r#"<parent link="nowhere"/>"#);
    match build(&bad) {
        Err(ModelBuildError::MissingLink { joint, role, link }) => {
            assert_eq!((joint.as_str(), role, link.as_str()), ("j", "parent", "nowhere"))
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn missing_child_link() {
    let bad = GOOD.replace(r#"<child link="arm"/>"#, r#"<child link="ghost"/>"#);
    assert!(matches!(build(&bad), Err(ModelBuildError::MissingLink { role: "child", .. })));
}

#[test]
fn cycle() {
    let bad = GOOD.replace("</robot>", r#"<joint name="back" type="fixed"><parent link="arm"/><child link="base"/></joint></robot>"#);
    let err = build(&bad).unwrap_err();
    assert!(matches!(err, ModelBuildError::Cycle { .. }), "{err:?}");
    assert!(err.to_string().contains("cycle"));
}

#[test]
fn two_roots() {
    let bad = GOOD.replace("</robot>", r#"<link name="loose"/></robot>"#);
    assert!(matches!(build(&bad), Err(ModelBuildError::Root { count: 2, .. })));
}

#[test]
fn unsupported_joint_type() {
    let bad = GOOD.replace(r#"type="revolute""#, r#"type="planar""#);
    let err = build(&bad).unwrap_err();
    assert!(matches!(&err, ModelBuildError::UnsupportedJoint { joint, kind } if joint == "j" && kind == "planar"), "{err:?}");
}

#[test]
fn unknown_joint_type_is_a_parse_error() {
    let bad = GOOD.replace(r#"type="revolute""#, r#"type="telescopic""#);
    assert!(matches!(build(&bad), Err(ModelBuildError::Parse(_))));
}

#[test]
fn zero_axis() {
    let bad = GOOD.replace(r#"<axis xyz="0 0 1"/>"#, r#"<axis xyz="0 0 0"/>"#);
    assert!(matches!(build(&bad), Err(ModelBuildError::ZeroAxis { .. })));
}

#[test]
fn negative_and_nan_mass() {
    let bad = GOOD.replace(r#"<mass value="1"/>"#, r#"<mass value="-1"/>"#);
    assert!(matches!(build(&bad), Err(ModelBuildError::InvalidMass { ref link, .. }) if link == "arm"));
    let bad = GOOD.replace(r#"<mass value="1"/>"#, r#"<mass value="NaN"/>"#);
    assert!(matches!(build(&bad), Err(ModelBuildError::InvalidMass { .. }) | Err(ModelBuildError::Parse(_))));
}

#[test]
fn non_physical_inertia() {
    let bad = GOOD.replace(r#"ixx="0.01""#, r#"ixx="0.05""#); // violates ixx ≤ iyy + izz
    assert!(matches!(build(&bad), Err(ModelBuildError::InvalidInertia { .. })));
}

#[test]
fn duplicate_link_name() {
    let bad = GOOD.replace(r#"<link name="arm">"#, r#"<link name="base">"#);
    assert!(matches!(build(&bad), Err(ModelBuildError::DuplicateName { kind: "link", .. }) | Err(ModelBuildError::Parse(_))));
}

#[test]
fn malformed_xml() {
    assert!(matches!(build("<robot name='x'><link name="), Err(ModelBuildError::Parse(_))));
}

#[test]
fn table_with_unknown_joint_or_wrong_urdf() {
    let table = cassie::SHIPPED_TABLE.replace("joint = \"hip_roll_left\"", "joint = \"hip_roll_middle\"");
    assert!(matches!(Cassie::from_strs(cassie::SHIPPED_URDF, &table), Err(ModelBuildError::UnknownName { .. })));
    assert!(matches!(Cassie::from_strs(GOOD, cassie::SHIPPED_TABLE), Err(ModelBuildError::InvalidValue { .. })));
    assert!(matches!(Cassie::from_strs(cassie::SHIPPED_URDF, "not = [toml"), Err(ModelBuildError::Description(_))));
}

#[test]
fn mismatched_state_length_nan_and_zero_quaternion() {
    let cassie = common::cassie();
    let model = &cassie.model;
    let mut data = Data::new(model);
    let q = cassie.keyframe("stand").unwrap().to_vec();
    assert_eq!(crba(model, &mut data, &q[..22]).unwrap_err(), StateError::Length { what: "q", expected: 23, got: 22 });
    let mut q_nan = q.clone();
    q_nan[9] = f64::NAN;
    assert_eq!(crba(model, &mut data, &q_nan).unwrap_err(), StateError::NonFinite { what: "q", index: 9 });
    let mut q0 = q.clone();
    q0[3..7].fill(0.0);
    assert!(matches!(crba(model, &mut data, &q0), Err(StateError::Quaternion { .. })));
    let v = vec![0.0; 21];
    assert!(matches!(nonlinear_effects(model, &mut data, &q, &v), Err(StateError::Length { what: "v", .. })));
}
