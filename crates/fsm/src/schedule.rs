//! The speed-scheduled gait: stance and flight durations, Raibert gains, pelvis height, swing
//! apex, footstep height, speed-integral gain and speed feedforward as functions of the commanded sagittal speed, by linear
//! interpolation in a table.

use serde::Deserialize;

use crate::error::{FsmError, positive};

/// Most rows a [`GaitSchedule`] holds (fixed, so evaluating it never allocates).
pub const MAX_SCHEDULE_ROWS: usize = 12;

/// One row of the gait table: the gait's values at one commanded speed.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaitPoint {
    /// Commanded sagittal speed of this row (m/s).
    pub speed: f64,
    /// Nominal stance duration (s).
    pub stance_duration: f64,
    /// Nominal flight duration (s).
    pub flight_duration: f64,
    /// Raibert gains (k_v on the speed error, k_p on the speed) as in
    /// [`crate::RaibertSettings::gains`].
    pub raibert_gains: [f64; 2],
    /// Pelvis height target above the stance toe (m): the SLIP rest length.
    pub rest_length: f64,
    /// Lift of the swing spline's mid knot (m), as [`crate::SwingSettings::mid_height`].
    pub swing_height: f64,
    /// Touchdown target of the swing toe relative to the pelvis (m, yaw frame z, negative), as
    /// [`crate::RaibertSettings::z`]; `None` (the column left out): that setting. Given in every
    /// row or in none. The swing spline ends there at the nominal touchdown, so it sets when the
    /// foot meets the ground: a target above the ground at the pelvis's touchdown height lands
    /// the foot after the clock has started the stance.
    #[serde(default)]
    pub footstep_z: Option<f64>,
    /// Gain of the sagittal speed integral (1/s), as the controller's `speed_integral_gain[0]`;
    /// `None` (the column left out): that setting. Given in every row or in none.
    #[serde(default)]
    pub speed_integral_gain: Option<f64>,
    /// Sagittal speed feedforward (m/s, ≥ 0, along the command's sign) added to the velocity the
    /// Raibert footstep sees, beside the speed integral's correction: the correction that the
    /// integral would otherwise have to build at this speed. `None` (the column left out): 0.
    /// Given in every row or in none.
    #[serde(default)]
    pub speed_feedforward: Option<f64>,
}

impl GaitPoint {
    fn lerp(&self, other: &GaitPoint, s: f64) -> GaitPoint {
        let l = |a: f64, b: f64| a + (b - a) * s;
        GaitPoint {
            speed: l(self.speed, other.speed),
            stance_duration: l(self.stance_duration, other.stance_duration),
            flight_duration: l(self.flight_duration, other.flight_duration),
            raibert_gains: [l(self.raibert_gains[0], other.raibert_gains[0]), l(self.raibert_gains[1], other.raibert_gains[1])],
            rest_length: l(self.rest_length, other.rest_length),
            swing_height: l(self.swing_height, other.swing_height),
            footstep_z: self.footstep_z.zip(other.footstep_z).map(|(a, b)| l(a, b)),
            speed_integral_gain: self.speed_integral_gain.zip(other.speed_integral_gain).map(|(a, b)| l(a, b)),
            speed_feedforward: self.speed_feedforward.zip(other.speed_feedforward).map(|(a, b)| l(a, b)),
        }
    }

    fn validate(&self) -> Result<(), FsmError> {
        if !self.speed.is_finite() {
            return Err(FsmError::InvalidSetting { field: "gait_schedule.speed", reason: "must be finite" });
        }
        positive(self.stance_duration, "gait_schedule.stance_duration")?;
        positive(self.flight_duration, "gait_schedule.flight_duration")?;
        positive(self.rest_length, "gait_schedule.rest_length")?;
        if !(self.swing_height.is_finite() && self.swing_height >= 0.0) {
            return Err(FsmError::InvalidSetting { field: "gait_schedule.swing_height", reason: "must be finite and >= 0" });
        }
        if !self.raibert_gains.iter().all(|g| g.is_finite() && *g >= 0.0) {
            return Err(FsmError::InvalidSetting { field: "gait_schedule.raibert_gains", reason: "must be finite and >= 0" });
        }
        if let Some(z) = self.footstep_z
            && !(z.is_finite() && (-1.2..=-0.5).contains(&z))
        {
            return Err(FsmError::InvalidSetting {
                field: "gait_schedule.footstep_z",
                reason: "must be in [-1.2, -0.5] m (below the pelvis)",
            });
        }
        if let Some(k) = self.speed_integral_gain
            && !(k.is_finite() && (0.0..=10.0).contains(&k))
        {
            return Err(FsmError::InvalidSetting { field: "gait_schedule.speed_integral_gain", reason: "must be in [0, 10] 1/s" });
        }
        if let Some(f) = self.speed_feedforward
            && !(f.is_finite() && (0.0..=2.0).contains(&f))
        {
            return Err(FsmError::InvalidSetting { field: "gait_schedule.speed_feedforward", reason: "must be in [0, 2] m/s" });
        }
        if self.rest_length > 1.1 || self.stance_duration > 1.0 || self.flight_duration > 0.3 {
            return Err(FsmError::InvalidSetting {
                field: "gait_schedule",
                reason: "rest_length <= 1.1 m, stance_duration <= 1 s and flight_duration <= 0.3 s",
            });
        }
        Ok(())
    }
}

/// The gait table, rows in increasing speed. Below the first row and above the last the end
/// rows hold (no extrapolation). Negative commands use |speed|.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GaitSchedule {
    rows: [GaitPoint; MAX_SCHEDULE_ROWS],
    len: usize,
}

impl GaitSchedule {
    /// A table from `rows` (1 to [`MAX_SCHEDULE_ROWS`], speeds strictly increasing).
    ///
    /// # Errors
    /// [`FsmError::InvalidSetting`] naming what is wrong.
    pub fn new(rows: &[GaitPoint]) -> Result<Self, FsmError> {
        if rows.is_empty() || rows.len() > MAX_SCHEDULE_ROWS {
            return Err(FsmError::InvalidSetting { field: "gait_schedule", reason: "must have 1 to 12 rows" });
        }
        for r in rows {
            r.validate()?;
        }
        if rows.iter().any(|r| r.footstep_z.is_some()) && rows.iter().any(|r| r.footstep_z.is_none()) {
            return Err(FsmError::InvalidSetting { field: "gait_schedule.footstep_z", reason: "must be given in every row or in none" });
        }
        if rows.iter().any(|r| r.speed_integral_gain.is_some()) && rows.iter().any(|r| r.speed_integral_gain.is_none()) {
            return Err(FsmError::InvalidSetting {
                field: "gait_schedule.speed_integral_gain",
                reason: "must be given in every row or in none",
            });
        }
        if rows.iter().any(|r| r.speed_feedforward.is_some()) && rows.iter().any(|r| r.speed_feedforward.is_none()) {
            return Err(FsmError::InvalidSetting {
                field: "gait_schedule.speed_feedforward",
                reason: "must be given in every row or in none",
            });
        }
        if rows.windows(2).any(|w| w[1].speed <= w[0].speed) {
            return Err(FsmError::InvalidSetting { field: "gait_schedule.speed", reason: "rows must be in strictly increasing speed" });
        }
        let mut table = [rows[0]; MAX_SCHEDULE_ROWS];
        table[..rows.len()].copy_from_slice(rows);
        Ok(Self { rows: table, len: rows.len() })
    }

    /// The rows.
    #[must_use]
    pub fn rows(&self) -> &[GaitPoint] {
        &self.rows[..self.len]
    }

    /// The gait at commanded sagittal speed `speed` (m/s): linear between the two rows around
    /// |speed|, the end rows beyond them. A non-finite speed gives the first row.
    #[must_use]
    pub fn at(&self, speed: f64) -> GaitPoint {
        let rows = self.rows();
        let v = if speed.is_finite() { speed.abs() } else { rows[0].speed };
        if v <= rows[0].speed {
            return GaitPoint { speed: v, ..rows[0] };
        }
        for w in rows.windows(2) {
            if v <= w[1].speed {
                return w[0].lerp(&w[1], (v - w[0].speed) / (w[1].speed - w[0].speed));
            }
        }
        GaitPoint { speed: v, ..rows[self.len - 1] }
    }
}
