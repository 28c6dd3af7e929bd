//! Tracking objectives (paper §III-D): each gives y, ẏ, J_y and J̇_y·v in the pelvis yaw frame
//! from `dynamics`, and the commanded output acceleration of paper eq. (3).

use dynamics::{Data, Model, point_jdot_v, point_velocity};
use nalgebra::{Matrix3, SMatrix, UnitQuaternion, Vector3};

use crate::NV;

/// What an objective measures. Bodies are model body indices; points are in the body frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ObjectiveKind {
    /// A point on `body` minus a point on `relative_to` (or the world origin), in the yaw frame (m).
    Translational {
        /// Body carrying the point.
        body: usize,
        /// The point (body frame, m).
        point: Vector3<f64>,
        /// Reference body and point, if relative.
        relative_to: Option<(usize, Vector3<f64>)>,
    },
    /// Orientation of `body`: the error is the rotation vector log(R_des Rᵀ) (world), expressed in
    /// the yaw frame; ẏ is the body's angular velocity in the yaw frame (rad, rad/s).
    Rotational {
        /// The body.
        body: usize,
    },
    /// One joint's position (rad): v index `v_index`, q index `v_index + 1`.
    Joint {
        /// Velocity index of the joint.
        v_index: usize,
    },
    /// Distance between two body points (m): the SLIP leg length of paper eq. (13).
    Distance {
        /// First body.
        body_a: usize,
        /// Point on it.
        point_a: Vector3<f64>,
        /// Second body.
        body_b: usize,
        /// Point on it.
        point_b: Vector3<f64>,
    },
}

impl ObjectiveKind {
    /// Output dimension: 3 for translational and rotational, 1 otherwise.
    pub fn dim(&self) -> usize {
        match self {
            ObjectiveKind::Translational { .. } | ObjectiveKind::Rotational { .. } => 3,
            _ => 1,
        }
    }
}

/// Which modes an objective is active in: [left stance, left flight, right stance, right flight,
/// standing (double support)]. The mode index of [`crate::OscInput::mode`].
pub type ModeMask = [bool; 5];

/// Number of modes in a [`ModeMask`].
pub const MODE_COUNT: usize = 5;

/// A tracking objective with its gains. Per-axis values use the first `dim` entries.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackingObjective {
    /// Name (for logs).
    pub name: String,
    /// What it measures.
    pub kind: ObjectiveKind,
    /// Proportional gains per axis (1/s²).
    pub kp: Vector3<f64>,
    /// Derivative gains per axis (1/s).
    pub kd: Vector3<f64>,
    /// Cost weights per axis.
    pub w: Vector3<f64>,
    /// Modes in which it is active.
    pub active: ModeMask,
    /// Whether its velocity error is replaced by the impact-invariant projection (eq. 11).
    pub projected: bool,
}

/// The desired trajectory of one objective at this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference {
    /// Desired output (translational/joint/distance; unused for rotational).
    pub y: Vector3<f64>,
    /// Desired output rate (yaw frame).
    pub ydot: Vector3<f64>,
    /// Desired output acceleration (feed-forward, yaw frame).
    pub yddot: Vector3<f64>,
    /// Desired orientation (rotational objectives only).
    pub orientation: UnitQuaternion<f64>,
    /// Multiplier of the weight this tick (time-varying weights, e.g. the swing foot's 0.5 → 4).
    pub weight_scale: f64,
    /// Multiplier of Kp and Kd this tick (time-varying gains, e.g. 0.5 → 1.5).
    pub gain_scale: f64,
}

impl Default for Reference {
    fn default() -> Self {
        Reference {
            y: Vector3::zeros(),
            ydot: Vector3::zeros(),
            yddot: Vector3::zeros(),
            orientation: UnitQuaternion::identity(),
            weight_scale: 1.0,
            gain_scale: 1.0,
        }
    }
}

/// An objective evaluated at the current state: everything in the yaw frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evaluation {
    /// Output dimension (1 or 3).
    pub dim: usize,
    /// Position error y_des − y (for rotations the rotation vector).
    pub position_error: Vector3<f64>,
    /// Measured output rate ẏ = J v.
    pub ydot: Vector3<f64>,
    /// Output Jacobian J_y (rows beyond `dim` are zero).
    pub jacobian: SMatrix<f64, 3, NV>,
    /// J̇_y v.
    pub jdot_v: Vector3<f64>,
}

impl Default for Evaluation {
    fn default() -> Self {
        Evaluation {
            dim: 0,
            position_error: Vector3::zeros(),
            ydot: Vector3::zeros(),
            jacobian: SMatrix::zeros(),
            jdot_v: Vector3::zeros(),
        }
    }
}

/// Rotation about world z by the pelvis heading: the yaw frame (spec: yaw = atan2 of the pelvis
/// x axis).
pub fn yaw_frame(pelvis_rotation: &Matrix3<f64>) -> Matrix3<f64> {
    let yaw = pelvis_rotation[(1, 0)].atan2(pelvis_rotation[(0, 0)]);
    *nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), yaw).matrix()
}

/// Evaluates `kind` at the state (q, v) whose velocity-level kinematics are in `data`. `yaw_t` is the
/// transpose of the yaw frame; the view frame's own rotation rate is neglected, as the authors do.
pub fn evaluate(
    model: &Model,
    data: &Data,
    q: &[f64],
    v: &[f64],
    kind: &ObjectiveKind,
    reference: &Reference,
    yaw_t: &Matrix3<f64>,
    scratch: &mut SMatrix<f64, 3, NV>,
    out: &mut Evaluation,
) -> Result<(), dynamics::StateError> {
    out.dim = kind.dim();
    out.jacobian.fill(0.0);
    match *kind {
        ObjectiveKind::Translational { body, point, relative_to } => {
            dynamics::point_jacobian(model, data, body, &point, scratch)?;
            let mut p = dynamics::point_position(data, body, &point);
            let mut pd = point_velocity(model, data, body, &point)?;
            let mut a = point_jdot_v(model, data, body, &point)?;
            out.jacobian.copy_from(scratch);
            if let Some((rb, rp)) = relative_to {
                dynamics::point_jacobian(model, data, rb, &rp, scratch)?;
                out.jacobian -= &*scratch;
                p -= dynamics::point_position(data, rb, &rp);
                pd -= point_velocity(model, data, rb, &rp)?;
                a -= point_jdot_v(model, data, rb, &rp)?;
            }
            out.jacobian = yaw_t * out.jacobian;
            out.position_error = reference.y - yaw_t * p;
            out.ydot = yaw_t * pd;
            out.jdot_v = yaw_t * a;
        }
        ObjectiveKind::Rotational { body } => {
            let mut j6 = SMatrix::<f64, 6, NV>::zeros();
            dynamics::frame_jacobian(model, data, body, &Vector3::zeros(), &mut j6)?;
            out.jacobian = yaw_t * j6.fixed_rows::<3>(3);
            let r = data.body_rotation[body];
            let err = reference.orientation.to_rotation_matrix().matrix() * r.transpose();
            let rv = nalgebra::Rotation3::from_matrix_unchecked(err).scaled_axis();
            out.position_error = yaw_t * rv;
            out.ydot = yaw_t * data.twist[body].w;
            out.jdot_v = yaw_t * data.bias_acceleration[body].w;
        }
        ObjectiveKind::Joint { v_index } => {
            out.jacobian[(0, v_index)] = 1.0;
            out.position_error = Vector3::new(reference.y.x - q[v_index + 1], 0.0, 0.0);
            out.ydot = Vector3::new(v[v_index], 0.0, 0.0);
            out.jdot_v = Vector3::zeros();
        }
        ObjectiveKind::Distance { body_a, point_a, body_b, point_b } => {
            let d = dynamics::point_position(data, body_a, &point_a) - dynamics::point_position(data, body_b, &point_b);
            let len = d.norm().max(1e-9);
            let u = d / len;
            dynamics::point_jacobian(model, data, body_a, &point_a, scratch)?;
            let mut row = u.transpose() * *scratch;
            dynamics::point_jacobian(model, data, body_b, &point_b, scratch)?;
            row -= u.transpose() * *scratch;
            out.jacobian.set_row(0, &row);
            let dv = point_velocity(model, data, body_a, &point_a)? - point_velocity(model, data, body_b, &point_b)?;
            let da = point_jdot_v(model, data, body_a, &point_a)? - point_jdot_v(model, data, body_b, &point_b)?;
            let along = u.dot(&dv);
            out.position_error = Vector3::new(reference.y.x - len, 0.0, 0.0);
            out.ydot = Vector3::new(along, 0.0, 0.0);
            out.jdot_v = Vector3::new(u.dot(&da) + (dv.norm_squared() - along * along) / len, 0.0, 0.0);
        }
    }
    Ok(())
}

/// Commanded output acceleration (paper eq. 3 with the projected velocity error of eq. 11):
/// ÿ_cmd = ÿ_des + s·Kp (y_des − y) + s·Kd (ẏ_des − ẏ − J_y v_proj).
pub fn commanded_acceleration(
    obj: &TrackingObjective,
    reference: &Reference,
    eval: &Evaluation,
    velocity_correction: &Vector3<f64>,
) -> Vector3<f64> {
    let s = reference.gain_scale;
    let vel_err = reference.ydot - eval.ydot - velocity_correction;
    let mut out = reference.yddot + (obj.kp * s).component_mul(&eval.position_error) + (obj.kd * s).component_mul(&vel_err);
    for k in eval.dim..3 {
        out[k] = 0.0;
    }
    out
}
