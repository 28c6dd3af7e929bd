//! Swing toe target: sole parallel to the ground (controller-spec §1.6).

use nalgebra::Vector3;

/// Target toe joint angle (rad): q_toe + atan2(Δz, |Δxy|) with Δ = rear point − front point,
/// both contact points in world (m). Target velocity 0.
///
/// Sign convention (Cassie, both legs): the toe joint axis points to the robot's right (world
/// −y at zero hip roll/yaw), so increasing q_toe raises the front of the foot. A foot with the
/// front low (Δz > 0) gets a larger target. Non-finite inputs give NaN.
#[must_use]
pub fn toe_target(q_toe: f64, rear_world: &Vector3<f64>, front_world: &Vector3<f64>) -> f64 {
    let d = rear_world - front_world;
    q_toe + d.z.atan2(d.x.hypot(d.y))
}
