//! Cassie: the model files shipped in `models/cassie/` and the robot facts a URDF cannot hold
//! (armature, springs, achilles rods, contact points, IMU, motors), read from `cassie.toml`.

use nalgebra::{Matrix3, Vector3};
use serde::Deserialize;

use crate::error::ModelBuildError;
use crate::model::{JointProperties, Model};

/// Configuration dimension: base position (3), quaternion (4), 16 joints.
pub const NQ: usize = 23;
/// Velocity dimension: base linear (3, world), angular (3, body), 16 joints.
pub const NV: usize = 22;
/// Number of motors.
pub const NU: usize = 10;

/// The shipped URDF text (`models/cassie/cassie.urdf`).
pub const SHIPPED_URDF: &str = include_str!("../../../models/cassie/cassie.urdf");
/// The shipped robot table (`models/cassie/cassie.toml`), the source both model files are
/// generated from.
pub const SHIPPED_TABLE: &str = include_str!("../../../models/cassie/cassie.toml");

/// One `[[joint]]` row of the table (only the fields URDF cannot hold are read here).
#[derive(Debug, Clone, Deserialize)]
pub struct JointRow {
    /// Joint name.
    pub name: String,
    /// Reflected rotor inertia (kg·m²).
    #[serde(default)]
    pub armature: f64,
    /// Spring stiffness about 0 (N·m/rad).
    #[serde(default)]
    pub stiffness: f64,
    /// Viscous damping (N·m·s/rad).
    #[serde(default)]
    pub damping: f64,
}

/// One `[[motor]]` row.
#[derive(Debug, Clone, Deserialize)]
pub struct MotorRow {
    /// Motor name, e.g. `hip_roll_left_motor`.
    pub name: String,
    /// Joint it drives.
    pub joint: String,
    /// Gear ratio (motor turns per joint turn).
    pub gear_ratio: f64,
    /// Rotor inertia, motor side (kg·m²).
    pub rotor_inertia: f64,
    /// Joint-side torque limit (N·m).
    pub effort: f64,
}

/// One `[[loop_closure]]` row.
#[derive(Debug, Clone, Deserialize)]
pub struct LoopClosureRow {
    /// Name, e.g. `achilles_left`.
    pub name: String,
    /// Link carrying point A.
    pub body_a: String,
    /// Point A in that link's frame (m).
    pub point_a: [f64; 3],
    /// Link carrying point B.
    pub body_b: String,
    /// Point B in that link's frame (m).
    pub point_b: [f64; 3],
    /// Rod length (m).
    pub length: f64,
}

/// One `[[contact]]` row.
#[derive(Debug, Clone, Deserialize)]
pub struct ContactRow {
    /// Name, e.g. `toe_front_left`.
    pub name: String,
    /// Link carrying the point.
    pub body: String,
    /// The point in that link's frame (m).
    pub point: [f64; 3],
    /// `"left"` or `"right"`.
    pub foot: String,
    /// `"front"` or `"rear"`.
    pub kind: String,
}

/// The `[imu]` table.
#[derive(Debug, Clone, Deserialize)]
pub struct ImuRow {
    /// Link carrying the IMU.
    pub body: String,
    /// Its position in that link's frame (m).
    pub position: [f64; 3],
}

/// A keyframe.
#[derive(Debug, Clone, Deserialize)]
pub struct KeyframeRow {
    /// Configuration (dim 23).
    pub qpos: Vec<f64>,
}

/// The parts of `cassie.toml` the Rust side reads.
#[derive(Debug, Clone, Deserialize)]
pub struct RobotTable {
    /// Joint rows.
    pub joint: Vec<JointRow>,
    /// Motor rows, in actuator order.
    pub motor: Vec<MotorRow>,
    /// Loop closures.
    pub loop_closure: Vec<LoopClosureRow>,
    /// Contact points.
    pub contact: Vec<ContactRow>,
    /// IMU placement.
    pub imu: ImuRow,
    /// Named configurations.
    #[serde(default)]
    pub keyframe: std::collections::BTreeMap<String, KeyframeRow>,
}

/// A contact point: its frame, body and position in the body frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactPoint {
    /// Frame index in the model.
    pub frame: usize,
    /// Body index.
    pub body: usize,
    /// Position in the body frame (m).
    pub point: Vector3<f64>,
}

/// A motor: the velocity index of its joint, gear ratio and joint-side limit.
#[derive(Debug, Clone, PartialEq)]
pub struct Motor {
    /// Motor name.
    pub name: String,
    /// Velocity index of the driven joint (q index is this + 1).
    pub v_index: usize,
    /// Gear ratio.
    pub gear_ratio: f64,
    /// Joint-side torque limit (N·m).
    pub effort: f64,
}

/// Which foot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// Left foot (index 0).
    Left = 0,
    /// Right foot (index 1).
    Right = 1,
}

/// Cassie's model plus the indices the controller and estimator use.
#[derive(Debug, Clone)]
pub struct Cassie {
    /// The rigid-body model (the achilles rods are its distance constraints 0 = left, 1 = right).
    pub model: Model,
    /// The robot table it was built with.
    pub table: RobotTable,
    /// Contact points per foot [left, right] × [front, rear].
    pub contacts: [[ContactPoint; 2]; 2],
    /// Motors in actuator order (left roll, yaw, pitch, knee, toe, then right).
    pub motors: Vec<Motor>,
    /// IMU frame index.
    pub imu_frame: usize,
    /// Body index of the pelvis (0), and of each toe [left, right].
    pub toe_bodies: [usize; 2],
    /// Velocity indices of the knee springs [left, right].
    pub knee_spring_v: [usize; 2],
    /// Velocity indices of the heel springs [left, right].
    pub heel_spring_v: [usize; 2],
}

fn v3(a: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

impl Cassie {
    /// Builds Cassie from the shipped URDF and table.
    pub fn shipped() -> Result<Cassie, ModelBuildError> {
        Cassie::from_strs(SHIPPED_URDF, SHIPPED_TABLE)
    }

    /// Builds Cassie from files.
    pub fn from_files(urdf: &std::path::Path, table: &std::path::Path) -> Result<Cassie, ModelBuildError> {
        let read = |p: &std::path::Path| {
            std::fs::read_to_string(p).map_err(|e| ModelBuildError::Io { path: p.display().to_string(), reason: e.to_string() })
        };
        Cassie::from_strs(&read(urdf)?, &read(table)?)
    }

    /// Builds Cassie from URDF text and table text.
    pub fn from_strs(urdf: &str, table: &str) -> Result<Cassie, ModelBuildError> {
        let mut model = Model::from_urdf_str(urdf)?;
        let table: RobotTable = toml::from_str(table).map_err(|e| ModelBuildError::Description(e.to_string()))?;
        if model.nq != NQ || model.nv != NV {
            return Err(ModelBuildError::InvalidValue {
                what: "Cassie model size".into(),
                reason: format!("nq = {}, nv = {}; expected {NQ}, {NV}", model.nq, model.nv),
            });
        }
        for j in &table.joint {
            if model.joint_velocity_index(&j.name).is_none() {
                continue; // fixed joints have no dof
            }
            let damping = model.dof[model.joint_velocity_index(&j.name).unwrap_or(0)].damping.max(j.damping);
            model.set_joint_properties(
                &j.name,
                JointProperties { armature: j.armature, damping, stiffness: j.stiffness, spring_reference: 0.0 },
            )?;
        }
        for c in &table.loop_closure {
            model.add_distance_constraint(&c.name, &c.body_a, v3(&c.point_a), &c.body_b, v3(&c.point_b), c.length)?;
        }
        let mut contacts = [[None; 2]; 2];
        for c in &table.contact {
            let frame = model.add_frame(&c.name, &c.body, v3(&c.point), Matrix3::identity())?;
            let f = &model.frames[frame];
            let side = match c.foot.as_str() {
                "left" => 0,
                "right" => 1,
                other => {
                    return Err(ModelBuildError::InvalidValue {
                        what: format!("foot of contact `{}`", c.name),
                        reason: format!("`{other}` is not left/right"),
                    });
                }
            };
            let kind = match c.kind.as_str() {
                "front" => 0,
                "rear" => 1,
                other => {
                    return Err(ModelBuildError::InvalidValue {
                        what: format!("kind of contact `{}`", c.name),
                        reason: format!("`{other}` is not front/rear"),
                    });
                }
            };
            contacts[side][kind] = Some(ContactPoint { frame, body: f.body, point: f.translation });
        }
        let get = |s: usize, k: usize| {
            contacts[s][k].ok_or_else(|| ModelBuildError::InvalidValue {
                what: "contacts".into(),
                reason: "need front and rear points on both feet".into(),
            })
        };
        let contacts = [[get(0, 0)?, get(0, 1)?], [get(1, 0)?, get(1, 1)?]];
        let imu_frame = model.add_frame("imu", &table.imu.body, v3(&table.imu.position), Matrix3::identity())?;
        let mut motors = Vec::new();
        for m in &table.motor {
            let v_index = model
                .joint_velocity_index(&m.joint)
                .ok_or_else(|| ModelBuildError::UnknownName { kind: "joint", name: m.joint.clone() })?;
            motors.push(Motor { name: m.name.clone(), v_index, gear_ratio: m.gear_ratio, effort: m.effort });
        }
        if motors.len() != NU {
            return Err(ModelBuildError::InvalidValue { what: "motors".into(), reason: format!("{} motors, expected {NU}", motors.len()) });
        }
        let body = |n: &str| model.body_index(n).ok_or_else(|| ModelBuildError::UnknownName { kind: "link", name: n.to_string() });
        let vidx =
            |n: &str| model.joint_velocity_index(n).ok_or_else(|| ModelBuildError::UnknownName { kind: "joint", name: n.to_string() });
        let toe_bodies = [body("toe_left")?, body("toe_right")?];
        let knee_spring_v = [vidx("knee_joint_left")?, vidx("knee_joint_right")?];
        let heel_spring_v = [vidx("ankle_spring_joint_left")?, vidx("ankle_spring_joint_right")?];
        Ok(Cassie { model, table, contacts, motors, imu_frame, toe_bodies, knee_spring_v, heel_spring_v })
    }

    /// A named keyframe's configuration (dim 23), e.g. `"stand"`.
    pub fn keyframe(&self, name: &str) -> Option<&[f64]> {
        self.table.keyframe.get(name).map(|k| k.qpos.as_slice())
    }
}
