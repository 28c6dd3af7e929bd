//! The controller's plan and contact forces as Foxglove scene entities, in the `world` frame.
//!
//! Entities (ids): `swing_left`/`swing_right` (the swing-foot spline as a line, its target — the
//! Raibert footstep — as a disc-like sphere, the spline's point at this tick as a small sphere),
//! and `contacts` (a sphere at each contact point of a stance foot and an arrow of the QP's
//! contact force, [`FORCE_SCALE`] m per N). The spline and forces are in the pelvis yaw frame in
//! the record; they are drawn in `world` about the record's pelvis position.

use controller::TickRecord;
use dynamics::{Cassie, Data, point_position};
use foxglove::messages::{
    ArrowPrimitive, Color, LinePrimitive, Point3, Pose, SceneEntity, SceneUpdate, SpherePrimitive, Timestamp, Vector3,
};
use nalgebra::{Matrix3, Rotation3, Vector3 as V3};

use crate::tf::{WORLD_FRAME, quaternion};

/// Length of a contact-force arrow per newton (m/N): 400 N, about Cassie's weight, is 0.4 m.
pub const FORCE_SCALE: f64 = 1e-3;
/// Forces below this (N) are not drawn.
const MIN_FORCE: f64 = 1.0;
/// Samples of a drawn swing spline.
const SPLINE_SAMPLES: usize = 24;
/// Colours: left, right (RGBA).
const SIDE_COLORS: [Color; 2] = [Color { r: 0.2, g: 0.5, b: 1.0, a: 1.0 }, Color { r: 1.0, g: 0.55, b: 0.1, a: 1.0 }];
const FORCE_COLOR: Color = Color { r: 0.9, g: 0.1, b: 0.1, a: 1.0 };
const SIDES: [&str; 2] = ["left", "right"];

fn point(p: &V3<f64>) -> Point3 {
    Point3 { x: p.x, y: p.y, z: p.z }
}

fn pose_at(p: &V3<f64>) -> Option<Pose> {
    Some(Pose { position: Some(Vector3 { x: p.x, y: p.y, z: p.z }), orientation: Some(quaternion(&Matrix3::identity())) })
}

fn sphere(p: &V3<f64>, d: f64, color: Color) -> SpherePrimitive {
    SpherePrimitive { pose: pose_at(p), size: Some(Vector3 { x: d, y: d, z: d }), color: Some(color) }
}

fn entity(id: &str, stamp: Timestamp) -> SceneEntity {
    SceneEntity { timestamp: Some(stamp), frame_id: WORLD_FRAME.into(), id: id.into(), ..Default::default() }
}

/// The pelvis yaw rotation (world ← yaw frame) of a wxyz quaternion.
fn yaw_rotation(q: &[f64]) -> Matrix3<f64> {
    let (w, x, y, z) = (q[0], q[1], q[2], q[3]);
    let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
    Rotation3::from_axis_angle(&V3::z_axis(), yaw).into_inner()
}

/// An arrow from `from` along `f` (world), [`FORCE_SCALE`] m per N.
fn force_arrow(from: &V3<f64>, f: &V3<f64>) -> ArrowPrimitive {
    let n = f.norm();
    // The arrow points along its pose's +x: rotate x onto f.
    let r = Rotation3::rotation_between(&V3::x(), f).unwrap_or_else(|| Rotation3::from_axis_angle(&V3::y_axis(), std::f64::consts::PI));
    let len = n * FORCE_SCALE;
    ArrowPrimitive {
        pose: Some(Pose { position: Some(Vector3 { x: from.x, y: from.y, z: from.z }), orientation: Some(quaternion(r.matrix())) }),
        shaft_length: 0.8 * len,
        shaft_diameter: 0.012,
        head_length: 0.2 * len,
        head_diameter: 0.03,
        color: Some(FORCE_COLOR),
    }
}

/// The scene of one record; `data` holds the forward kinematics of `r.q`.
pub(crate) fn scene(r: &TickRecord, cassie: &Cassie, data: &Data, stamp: Timestamp) -> SceneUpdate {
    let pelvis = V3::new(r.q[0], r.q[1], r.q[2]);
    let ryaw = yaw_rotation(&r.q[3..7]);
    let world = |p: &V3<f64>| pelvis + ryaw * p;
    let mut entities = Vec::with_capacity(3);
    for (k, side) in SIDES.iter().enumerate() {
        let mut e = entity(&format!("swing_{side}"), stamp);
        if let Some(s) = &r.swing[k] {
            let [t0, _, t2] = s.times();
            if r.t >= t0 && r.t <= t2 {
                let points = (0..=SPLINE_SAMPLES)
                    .map(|j| point(&world(&s.sample(t0 + (t2 - t0) * j as f64 / SPLINE_SAMPLES as f64).position)))
                    .collect();
                e.lines.push(LinePrimitive {
                    pose: pose_at(&V3::zeros()),
                    thickness: 0.01,
                    points,
                    color: Some(SIDE_COLORS[k]),
                    ..Default::default()
                });
                let target = world(&s.knots()[2]);
                let mut disc = sphere(&target, 0.08, SIDE_COLORS[k]);
                disc.size = Some(Vector3 { x: 0.12, y: 0.08, z: 0.01 });
                e.spheres.push(disc);
                e.spheres.push(sphere(&world(&s.sample(r.t).position), 0.035, SIDE_COLORS[k]));
            }
        }
        entities.push(e);
    }
    let mut contacts = entity("contacts", stamp);
    for (k, foot) in cassie.contacts.iter().enumerate() {
        for (j, c) in foot.iter().enumerate() {
            let i = 3 * (2 * k + j);
            let f = ryaw * V3::new(r.contact_forces[i], r.contact_forces[i + 1], r.contact_forces[i + 2]);
            if !(f.iter().all(|x| x.is_finite()) && f.norm() >= MIN_FORCE) {
                continue;
            }
            let p = point_position(data, c.body, &c.point);
            contacts.spheres.push(sphere(&p, 0.03, SIDE_COLORS[k]));
            contacts.arrows.push(force_arrow(&p, &f));
        }
    }
    entities.push(contacts);
    SceneUpdate { deletions: Vec::new(), entities }
}
