//! Swing-foot trajectory: a C² cubic spline through 3 knots (controller-spec §1.5).

use nalgebra::Vector3;
use serde::Deserialize;

use super::raibert::{RaibertSettings, clamp_footstep};
use crate::Side;
use crate::error::{FsmError, finite, interval, non_negative};

/// End conditions of the 3-knot cubic spline. Both give C² continuity at the mid knot.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SwingEndCondition {
    /// Not-a-knot: the third derivative is continuous at the mid knot. With 3 knots this makes
    /// each axis one quadratic through the 3 points (zero jerk), which is what Drake's
    /// `CubicWithContinuousSecondDerivatives` (non-periodic) gives the authors. Default.
    #[default]
    NotAKnot,
    /// Natural: zero acceleration at liftoff and touchdown.
    Natural,
}

/// Settings of the swing trajectory.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SwingSettings {
    /// Mid-knot time as a fraction of the swing interval. Default 0.6.
    pub mid_time_fraction: f64,
    /// Mid-knot position as a fraction of the way from liftoff to target. Default 0.8.
    pub mid_progress: f64,
    /// Lift added to the mid knot's z (m). Default 0.30 (`mid_foot_height`).
    pub mid_height: f64,
    /// The lift is scaled by clamp(v_x/this, lo, hi), v_x the world pelvis x velocity (m/s).
    /// Default 2.5.
    pub lift_speed_scale: f64,
    /// Clamp [lo, hi] of the lift scale. Default [1.0, 1.4].
    pub lift_scale_limits: [f64; 2],
    /// End conditions. Default [`SwingEndCondition::NotAKnot`].
    pub end_condition: SwingEndCondition,
    /// While a late touchdown holds the flight past the planned touchdown
    /// (`gait.touchdown.max_flight_extension`), the target keeps descending at the spline's
    /// touchdown vertical velocity ([`SwingTrajectory::sample_past_touchdown`]) instead of
    /// stopping at the footstep. Default true.
    pub descend_when_overdue: bool,
    /// The largest descent below the footstep while overdue (m, ≥ 0). Default 0.05.
    pub max_overdue_descent: f64,
}

impl Default for SwingSettings {
    fn default() -> Self {
        Self {
            mid_time_fraction: 0.6,
            mid_progress: 0.8,
            mid_height: 0.30,
            lift_speed_scale: 2.5,
            lift_scale_limits: [1.0, 1.4],
            end_condition: SwingEndCondition::NotAKnot,
            descend_when_overdue: true,
            max_overdue_descent: 0.05,
        }
    }
}

impl SwingSettings {
    /// Check: mid time fraction in (0, 1), progress finite, height ≥ 0, speed scale > 0,
    /// limits an interval, overdue descent in [0, 0.3] m.
    ///
    /// # Errors
    /// [`FsmError::InvalidSetting`] naming the first bad field.
    pub fn validate(&self) -> Result<(), FsmError> {
        let f = self.mid_time_fraction;
        if !(f.is_finite() && f > 0.0 && f < 1.0) {
            return Err(FsmError::InvalidSetting { field: "swing.mid_time_fraction", reason: "must be in (0, 1)" });
        }
        finite(self.mid_progress, "swing.mid_progress")?;
        non_negative(self.mid_height, "swing.mid_height")?;
        crate::error::positive(self.lift_speed_scale, "swing.lift_speed_scale")?;
        non_negative(self.max_overdue_descent, "swing.max_overdue_descent")?;
        if self.max_overdue_descent > 0.3 {
            return Err(FsmError::InvalidSetting { field: "swing.max_overdue_descent", reason: "must be <= 0.3 m" });
        }
        interval(self.lift_scale_limits, "swing.lift_scale_limits")
    }
}

/// Position, velocity and acceleration of the swing target at one time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwingSample {
    /// Foot minus pelvis origin, yaw frame (m).
    pub position: Vector3<f64>,
    /// Its time derivative (m/s).
    pub velocity: Vector3<f64>,
    /// Its second time derivative (m/s²).
    pub acceleration: Vector3<f64>,
}

/// Swing-foot target relative to the pelvis origin in the yaw frame: a cubic spline through
/// (t0, Y0), (t1, Y1), (t2, Y2), C² at t1, with the end condition of [`SwingEndCondition`].
/// Constant outside [t0, t2] (position held, velocity and acceleration 0). Fixed-size storage.
///
/// # Example
/// ```
/// use nalgebra::Vector3;
/// use fsm::{RaibertSettings, Side, SwingSettings, SwingTrajectory};
/// let y0 = Vector3::new(-0.1, 0.1, -0.85);
/// let y2 = Vector3::new(0.1, 0.1, -0.875);
/// let traj = SwingTrajectory::from_footstep(0.0, 0.5, &y0, &y2, 1.0, Side::Left,
///     &SwingSettings::default(), &RaibertSettings::default())?;
/// assert!((traj.sample(0.5).position - y2).norm() < 1e-12);
/// # Ok::<(), fsm::FsmError>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwingTrajectory {
    times: [f64; 3],
    knots: [Vector3<f64>; 3],
    /// Second derivative at each knot (m/s²).
    second: [Vector3<f64>; 3],
}

impl SwingTrajectory {
    /// The spline through `knots` at `times` (s, strictly increasing).
    ///
    /// # Errors
    /// [`FsmError::NonFiniteInput`] for a non-finite time or knot, [`FsmError::EmptySwingInterval`]
    /// unless t0 < t1 < t2.
    pub fn new(times: [f64; 3], knots: [Vector3<f64>; 3], end: SwingEndCondition) -> Result<Self, FsmError> {
        if !times.iter().all(|t| t.is_finite()) {
            return Err(FsmError::NonFiniteInput("swing times"));
        }
        if !knots.iter().all(|k| k.iter().all(|x| x.is_finite())) {
            return Err(FsmError::NonFiniteInput("swing knots"));
        }
        if !(times[0] < times[1] && times[1] < times[2]) {
            return Err(FsmError::EmptySwingInterval { t0: times[0], tf: times[2] });
        }
        let h0 = times[1] - times[0];
        let h1 = times[2] - times[1];
        // Second divided difference f[t0, t1, t2].
        let dd = ((knots[2] - knots[1]) / h1 - (knots[1] - knots[0]) / h0) / (h0 + h1);
        let second = match end {
            // Quadratic: constant second derivative 2·f[t0,t1,t2].
            SwingEndCondition::NotAKnot => [dd * 2.0; 3],
            // M0 = M2 = 0, h0 M0 + 2(h0 + h1) M1 + h1 M2 = 6 (h0 + h1) f[t0,t1,t2].
            SwingEndCondition::Natural => [Vector3::zeros(), dd * 3.0, Vector3::zeros()],
        };
        Ok(Self { times, knots, second })
    }

    /// The authors' swing: knots at liftoff `t0`, t0 + 0.6(tf − t0) and touchdown `tf`;
    /// Y0 = `liftoff` (foot − pelvis at liftoff), Y2 = `target` (e.g. [`crate::raibert_footstep`]),
    /// Y1 = Y0 + 0.8(Y2 − Y0) with z raised by clamp(v_x/2.5, 1, 1.4)·0.30 m; Y1 and Y2 clamped by
    /// [`clamp_footstep`]. `v_x_world` is the world pelvis x velocity (m/s).
    ///
    /// # Errors
    /// As [`SwingTrajectory::new`]; also [`FsmError::NonFiniteInput`] for `v_x_world`.
    pub fn from_footstep(
        t0: f64,
        tf: f64,
        liftoff: &Vector3<f64>,
        target: &Vector3<f64>,
        v_x_world: f64,
        side: Side,
        settings: &SwingSettings,
        footstep: &RaibertSettings,
    ) -> Result<Self, FsmError> {
        if !v_x_world.is_finite() {
            return Err(FsmError::NonFiniteInput("v_x_world"));
        }
        let t1 = t0 + settings.mid_time_fraction * (tf - t0);
        let [lo, hi] = settings.lift_scale_limits;
        let mut mid = liftoff + (target - liftoff) * settings.mid_progress;
        mid.z += (v_x_world / settings.lift_speed_scale).clamp(lo, hi) * settings.mid_height;
        let mid = clamp_footstep(&mid, side, footstep);
        let end = clamp_footstep(target, side, footstep);
        Self::new([t0, t1, tf], [*liftoff, mid, end], settings.end_condition)
    }

    /// Knot times [t0, t1, t2] (s).
    #[must_use]
    pub fn times(&self) -> [f64; 3] {
        self.times
    }

    /// Knots [Y0, Y1, Y2] (m, yaw frame).
    #[must_use]
    pub fn knots(&self) -> [Vector3<f64>; 3] {
        self.knots
    }

    /// Position, velocity and acceleration at `t` (s); held constant outside [t0, t2]. A NaN `t`
    /// gives NaN output.
    #[must_use]
    pub fn sample(&self, t: f64) -> SwingSample {
        let [t0, t1, t2] = self.times;
        if t <= t0 || t >= t2 {
            let position = if t <= t0 { self.knots[0] } else { self.knots[2] };
            if t.is_nan() {
                let nan = Vector3::repeat(f64::NAN);
                return SwingSample { position: nan, velocity: nan, acceleration: nan };
            }
            return SwingSample { position, velocity: Vector3::zeros(), acceleration: Vector3::zeros() };
        }
        let k = usize::from(t >= t1);
        self.piece(k, t - self.times[k])
    }

    /// Piece `k` (0: [t0, t1], 1: [t1, t2]) evaluated `s` s after its start:
    /// S(s) = y0 + b s + m0/2 s² + (m1 − m0)/(6h) s³.
    fn piece(&self, k: usize, s: f64) -> SwingSample {
        let h = self.times[k + 1] - self.times[k];
        let (y0, y1) = (self.knots[k], self.knots[k + 1]);
        let (m0, m1) = (self.second[k], self.second[k + 1]);
        let b = (y1 - y0) / h - (m0 * 2.0 + m1) * (h / 6.0);
        let d = (m1 - m0) / (6.0 * h);
        SwingSample {
            position: y0 + b * s + m0 * (0.5 * s * s) + d * (s * s * s),
            velocity: b + m0 * s + d * (3.0 * s * s),
            acceleration: m0 + d * (6.0 * s),
        }
    }

    /// Like [`SwingTrajectory::sample`], but past the touchdown time t2 the target keeps moving
    /// down at the spline's vertical velocity at t2 (m/s, if it is downward), for at most
    /// `max_descent` (m) below the footstep Y2; x and y stay at Y2. For a touchdown that is late:
    /// the foot goes on to meet the ground instead of stopping above it.
    #[must_use]
    pub fn sample_past_touchdown(&self, t: f64, max_descent: f64) -> SwingSample {
        let t2 = self.times[2];
        if t.is_nan() || t <= t2 {
            return self.sample(t);
        }
        let vz = self.end_velocity().z.min(0.0);
        let max_descent = max_descent.max(0.0);
        let drop = -vz * (t - t2);
        let mut position = self.knots[2];
        position.z -= drop.min(max_descent);
        let velocity = if drop < max_descent { Vector3::new(0.0, 0.0, vz) } else { Vector3::zeros() };
        SwingSample { position, velocity, acceleration: Vector3::zeros() }
    }

    /// The spline's velocity at touchdown t2 (m/s, yaw frame): the end slope of its last piece.
    #[must_use]
    pub fn end_velocity(&self) -> Vector3<f64> {
        self.piece(1, self.times[2] - self.times[1]).velocity
    }
}
