//! The authors' running objectives for Cassie (controller-spec §1.3), as [`TrackingObjective`]s.

use dynamics::Cassie;
use nalgebra::Vector3;

use crate::error::OscError;
use crate::objective::{ObjectiveKind, Reference, TrackingObjective};

/// Index of each objective in [`running_objectives`]'s list (and so in the reference slice).
pub mod index {
    /// Pelvis origin minus left toe origin, in left stance.
    pub const PELVIS_LEFT_STANCE: usize = 0;
    /// Pelvis origin minus right toe origin, in right stance.
    pub const PELVIS_RIGHT_STANCE: usize = 1;
    /// Pelvis orientation.
    pub const PELVIS_ROTATION: usize = 2;
    /// Left toe origin minus pelvis origin.
    pub const LEFT_FOOT: usize = 3;
    /// Right toe origin minus pelvis origin.
    pub const RIGHT_FOOT: usize = 4;
    /// Left toe joint.
    pub const LEFT_TOE: usize = 5;
    /// Right toe joint.
    pub const RIGHT_TOE: usize = 6;
    /// Left hip yaw joint.
    pub const LEFT_HIP_YAW: usize = 7;
    /// Right hip yaw joint.
    pub const RIGHT_HIP_YAW: usize = 8;
    /// Pelvis origin minus left toe origin, all three axes, while standing.
    pub const PELVIS_STAND: usize = 9;
    /// Number of objectives.
    pub const COUNT: usize = 10;
}

/// Mode indices of [`crate::OscInput::mode`] for these objectives.
pub mod mode {
    /// Left stance.
    pub const LS: usize = 0;
    /// Flight after left stance.
    pub const LF: usize = 1;
    /// Right stance.
    pub const RS: usize = 2;
    /// Flight after right stance.
    pub const RF: usize = 3;
    /// Standing in double support.
    pub const STAND: usize = 4;
}
use mode::{LF, LS, RF, RS, STAND};

fn mask(modes: &[usize]) -> crate::objective::ModeMask {
    let mut m = [false; crate::objective::MODE_COUNT];
    for &k in modes {
        m[k] = true;
    }
    m
}

/// The running objectives with the authors' gains (W, Kp, Kd per axis, yaw frame), all flagged
/// for the projection as in the authors' running main, and the standing ones (mode
/// [`mode::STAND`]: the pelvis held in all three axes over the feet, its orientation and the hip
/// yaws). Order: see [`index`].
pub fn running_objectives(cassie: &Cassie) -> Result<Vec<TrackingObjective>, OscError> {
    let model = &cassie.model;
    let body = |n: &str| model.body_index(n).ok_or_else(|| OscError::Objective { name: n.to_string(), reason: "no such body".into() });
    let vidx =
        |n: &str| model.joint_velocity_index(n).ok_or_else(|| OscError::Objective { name: n.to_string(), reason: "no such joint".into() });
    let (pelvis, toe_l, toe_r) = (body("pelvis")?, body("toe_left")?, body("toe_right")?);
    let o = Vector3::zeros();
    let v = Vector3::new;
    let obj = |name: &str, kind, kp, kd, w, active| TrackingObjective { name: name.to_string(), kind, kp, kd, w, active, projected: true };
    let pelvis_kp = v(0.0, 40.0, 115.0);
    let pelvis_kd = v(0.0, 10.0, 5.0);
    let pelvis_w = v(0.0, 1.0, 5.0);
    let foot_kp = v(125.0, 75.0, 75.0);
    let foot_kd = v(5.0, 5.0, 5.0);
    let foot_w = v(10.0, 100.0, 10.0);
    let rel = |b: usize, r: usize| ObjectiveKind::Translational { body: b, point: o, relative_to: Some((r, o)) };
    Ok(vec![
        obj("pelvis_trans_left_stance", rel(pelvis, toe_l), pelvis_kp, pelvis_kd, pelvis_w, mask(&[LS])),
        obj("pelvis_trans_right_stance", rel(pelvis, toe_r), pelvis_kp, pelvis_kd, pelvis_w, mask(&[RS])),
        obj(
            "pelvis_rot",
            ObjectiveKind::Rotational { body: pelvis },
            v(150.0, 200.0, 0.0),
            v(10.0, 10.0, 5.0),
            v(10.0, 5.0, 1.0),
            mask(&[LS, LF, RS, RF, STAND]),
        ),
        obj("left_foot", rel(toe_l, pelvis), foot_kp, foot_kd, foot_w, mask(&[RS, LF, RF])),
        obj("right_foot", rel(toe_r, pelvis), foot_kp, foot_kd, foot_w, mask(&[LS, LF, RF])),
        obj(
            "left_toe",
            ObjectiveKind::Joint { v_index: vidx("toe_left")? },
            v(1500.0, 0.0, 0.0),
            v(10.0, 0.0, 0.0),
            v(0.01, 0.0, 0.0),
            mask(&[RS, LF, RF]),
        ),
        obj(
            "right_toe",
            ObjectiveKind::Joint { v_index: vidx("toe_right")? },
            v(1500.0, 0.0, 0.0),
            v(10.0, 0.0, 0.0),
            v(0.01, 0.0, 0.0),
            mask(&[LS, LF, RF]),
        ),
        obj(
            "hip_yaw_left",
            ObjectiveKind::Joint { v_index: vidx("hip_yaw_left")? },
            v(100.0, 0.0, 0.0),
            v(7.0, 0.0, 0.0),
            v(2.5, 0.0, 0.0),
            mask(&[LS, LF, RS, RF, STAND]),
        ),
        obj(
            "hip_yaw_right",
            ObjectiveKind::Joint { v_index: vidx("hip_yaw_right")? },
            v(100.0, 0.0, 0.0),
            v(7.0, 0.0, 0.0),
            v(2.5, 0.0, 0.0),
            mask(&[LS, LF, RS, RF, STAND]),
        ),
        // Standing: critically damped-ish PD on all three axes (ζ ≈ 1 at ω = 7–10 rad/s).
        obj("pelvis_stand", rel(pelvis, toe_l), v(50.0, 50.0, 100.0), v(14.0, 14.0, 20.0), v(10.0, 10.0, 10.0), mask(&[STAND])),
    ])
}

/// Fixed targets near Cassie's standing pose for [`running_objectives`] (zero rates): pelvis
/// 0.9 m above and 0.1 m beside the stance toe, feet 0.8 m below and 0.12 m beside the pelvis,
/// toes at −1.6 rad. A feasible task for tests, benches and solver cross-checks, not a gait.
pub fn standing_references() -> Vec<Reference> {
    let mut r = vec![Reference::default(); index::COUNT];
    r[index::PELVIS_LEFT_STANCE].y = Vector3::new(0.0, -0.1, 0.9);
    r[index::PELVIS_RIGHT_STANCE].y = Vector3::new(0.0, 0.1, 0.9);
    r[index::LEFT_FOOT].y = Vector3::new(0.05, 0.12, -0.8);
    r[index::RIGHT_FOOT].y = Vector3::new(0.05, -0.12, -0.8);
    r[index::LEFT_TOE].y.x = -1.6;
    r[index::RIGHT_TOE].y.x = -1.6;
    r
}
