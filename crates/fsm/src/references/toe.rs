//! Toe target: sole parallel to the ground (controller-spec §1.6).

use nalgebra::Vector3;
use serde::Deserialize;

use crate::error::FsmError;

/// Settings of the toe target.
#[derive(Clone, Copy, Debug, PartialEq, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ToeSettings {
    /// Track the target's rate ([`toe_target_rate`]) as the desired toe velocity, so that the
    /// toe's damping acts on the sole's pitch rate in world. Off (the authors' code): the desired
    /// velocity is 0 and the damping resists the toe following a sole that the swinging leg tilts.
    /// Default false: at 3.0 m/s (with a higher toe Kd and weight) it lowers the toe-rate spike
    /// after touchdown, but 2.5–2.75 m/s then fall in 60 s runs (docs/experiments.md, "Known gaps").
    pub track_rate: bool,
}

impl ToeSettings {
    /// Nothing to check (kept so every settings table validates alike).
    ///
    /// # Errors
    /// None today.
    pub fn validate(&self) -> Result<(), FsmError> {
        Ok(())
    }
}

/// Target toe joint angle (rad): q_toe + atan2(Δz, |Δxy|) with Δ = rear point − front point,
/// both contact points in world (m).
///
/// Sign convention (Cassie, both legs): the toe joint axis points to the robot's right (world
/// −y at zero hip roll/yaw), so increasing q_toe raises the front of the foot. A foot with the
/// front low (Δz > 0) gets a larger target. Non-finite inputs give NaN.
#[must_use]
pub fn toe_target(q_toe: f64, rear_world: &Vector3<f64>, front_world: &Vector3<f64>) -> f64 {
    let d = rear_world - front_world;
    q_toe + d.z.atan2(d.x.hypot(d.y))
}

/// Time derivative of [`toe_target`] (rad/s) for the toe rate `qd_toe` (rad/s) and the world
/// velocities of the rear and front contact points (m/s): q̇_toe + d/dt atan2(Δz, h), h = |Δxy|,
/// = q̇_toe + (h Δż − Δz ḣ) / (h² + Δz²), ḣ = (Δx Δẋ + Δy Δẏ) / h. The toe velocity that keeps the
/// sole's pitch (in world) still. Non-finite inputs or coincident points give NaN.
#[must_use]
pub fn toe_target_rate(
    qd_toe: f64,
    rear_world: &Vector3<f64>,
    front_world: &Vector3<f64>,
    rear_velocity: &Vector3<f64>,
    front_velocity: &Vector3<f64>,
) -> f64 {
    let d = rear_world - front_world;
    let dd = rear_velocity - front_velocity;
    let h = d.x.hypot(d.y);
    if h == 0.0 {
        return f64::NAN;
    }
    let hd = (d.x * dd.x + d.y * dd.y) / h;
    qd_toe + (h * dd.z - d.z * hd) / (h * h + d.z * d.z)
}
